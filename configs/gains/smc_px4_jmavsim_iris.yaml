# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 2065.3632 (xy 1313.4496, z 751.9137, yaw 0.0000)
#   step: 1063.3604 (xy 687.6330, z 375.7274, yaw 0.0000)
# a1 (= k2, eq. 12) raised from the PSO's 1.3247 to 1.4 by hand (2026-12-22): x and y end the step creeping into the 2 %
# band along s = a1 e + e_dot = 0 (e ~ exp(-a1 t)); on the fake vehicle with EKF2's error emulated
# (fly --airframe jmavsim_iris) a1 1.3247 / 1.37 / 1.40 / 1.42 / 1.45 / 1.6 gave x Ts 2.57 / 2.41 / 2.36 / 2.29 / 2.15 / 3.68 s
# at Mp 0.77 / 0.88 / 0.93 / 1.02 / 1.54 / 3.76 % (y alike, 0.2 s slower); the PSO's loop has no EKF2 error and
# could not buy that margin (targets at 2.3 s: score 1988 against 2065, the same a1). On PX4 SITL y Ts 3.03 -> 2.55 s.
# Tuned before the airframe got its command delay (configs/px4_airframes/jmavsim_iris.yaml motor.command_delay,
# 8 ms, 2026-12-22): simulate --airframe jmavsim_iris step, truth, with it x 1.77 % / 2.25 s, y 1.45 / 2.51, z 0.01 / 2.85,
# yaw 0.23 / 2.09; without it 1.70 / 2.33, 1.41 / 2.54, 0.00 / 2.84, 0.00 / 2.12. Not re-tuned: PX4 SITL flies it as before.
# (That sweep was on the fake's first EKF2 emulation, the node's model inverted; with sitl.estimation.Ekf2Error,
# fitted on PX4's logs against the truth, a1 1.3247 / 1.37 / 1.40 / 1.45 fly x 0.62 / 0.67 / 0.70 / 0.92 % at
# 2.61 / 2.43 / 2.35 / 2.15 s and y 0.58 / 0.62 / 0.64 / 0.72 % at 2.89 / 2.62 / 2.54 / 2.35 s (2026-12-22, lockstep,
# rescored in the 2 % band): the same order; 1.40 kept, flown on PX4 since (docs/px4-sitl.md).)
# yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris with yaw_authority 5, yaw_rate_lead_s 0.3: Mp 0.00 % Ts 2.117 s on a 90 deg step in simulate --airframe, at most 0.59 of the band after coming within half of it
controller: smc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on step (39.5
  s) + step (39.5 s, outer loop 0.03 s late), ekf-like noise, PX4 airframe jmavsim_iris
  with PX4''s inner loop (outer SMC at 100 Hz, as simulate --airframe), targets score
  (x Mp <= 4.5 %, Ts <= 2.5 s; y Mp <= 4.5 %, Ts <= 2.5 s; z Mp <= 3 %, Ts <= 4 s,
  2 % band) (sum of the flights) 2065.3632; yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py
  on jmavsim_iris: Mp 0.57 % Ts 2.242 s on a 90 deg step in simulate --airframe; yaw
  reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris:
  Mp 1.73 % Ts 2.420 s on a 90 deg step in simulate --airframe, at most 0.87 of the
  band after coming within half of it; a1 = k2 = 1.4 by hand on the fake vehicle with
  EKF2''s error (see the comment above); yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py
  on jmavsim_iris with yaw_authority 5, yaw_rate_lead_s 0.3: Mp 0.00 % Ts 2.117 s
  on a 90 deg step in simulate --airframe, at most 0.59 of the band after coming within
  half of it'
gains:
  a1: 1.4
  a2: 6.919390674768408
  k2: 1.4
  b1x: 3.047159757381532
  b2x: 1.2634290200140732
  b1y: 3.8032072451139003
  b2y: 1.1502517032363127
  c_x: 2.596852202500518
  c_y: 1.9004971810058462
  b3: 4.153679092264579
  b4: 3.490407054453609
  a3: 9.502946823187566
  k5: 0.09684936270575639
  k6: 0.025945997204194413
  a4: 2.6
  k7: 0.1
  k8: 0.11699999999999999
  k4: 0.352670268846504
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
