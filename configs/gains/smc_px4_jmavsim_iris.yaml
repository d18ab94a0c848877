# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 2065.3361 (xy 1313.4152, z 751.9209, yaw 0.0000)
#   step: 1063.3091 (xy 687.5790, z 375.7300, yaw 0.0000)
# yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris: Mp 0.57 % Ts 2.242 s on a 90 deg step in simulate --airframe
controller: smc
source: 'outer gains: PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on step (39.5
  s) + step (39.5 s, outer loop 0.03 s late), ekf-like noise, PX4 airframe jmavsim_iris
  with PX4''s inner loop (outer SMC at 100 Hz, as simulate --airframe), targets score
  (x Mp <= 4.5 %, Ts <= 2.5 s; y Mp <= 4.5 %, Ts <= 2.5 s; z Mp <= 3 %, Ts <= 4 s,
  2 % band) (sum of the flights) 2065.3361'
gains:
  a1: 1.3245244062686616
  a2: 6.921463222596117
  k2: 1.3245244062686616
  b1x: 3.051789885224209
  b2x: 1.2633281043898836
  b1y: 3.8009522255822206
  b2y: 1.1495640464522834
  c_x: 2.5971287403196253
  c_y: 1.9023223527817976
  b3: 4.148821362225585
  b4: 3.495787582413315
  a3: 9.502946823187566
  k5: 0.09684936270575639
  k6: 0.025945997204194413
  a4: 2.5
  k7: 0.1
  k8: 0.11249999999999999
  k4: 0.3527759032923607
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
