# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 2065.3632 (xy 1313.4496, z 751.9137, yaw 0.0000)
#   step: 1063.3604 (xy 687.6330, z 375.7274, yaw 0.0000)
# yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris: Mp 1.73 % Ts 2.420 s on a 90 deg step in simulate --airframe, at most 0.87 of the band after coming within half of it
controller: smc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on step (39.5
  s) + step (39.5 s, outer loop 0.03 s late), ekf-like noise, PX4 airframe jmavsim_iris
  with PX4''s inner loop (outer SMC at 100 Hz, as simulate --airframe), targets score
  (x Mp <= 4.5 %, Ts <= 2.5 s; y Mp <= 4.5 %, Ts <= 2.5 s; z Mp <= 3 %, Ts <= 4 s,
  2 % band) (sum of the flights) 2065.3632; yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py
  on jmavsim_iris: Mp 0.57 % Ts 2.242 s on a 90 deg step in simulate --airframe; yaw
  reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris:
  Mp 1.73 % Ts 2.420 s on a 90 deg step in simulate --airframe, at most 0.87 of the
  band after coming within half of it'
gains:
  a1: 1.3247239941523608
  a2: 6.919390674768408
  k2: 1.3247239941523608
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
  a4: 2.9
  k7: 0.1
  k8: 0.13049999999999998
  k4: 0.352670268846504
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
