# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# eq. (45) score 1437.3966 (xy 491.2241, z 497.7221, yaw 448.4504)
#   tuning: 721.8998 (xy 193.7806, z 232.6891, yaw 295.4302)
#   step: 715.4968 (xy 297.4436, z 265.0330, yaw 153.0202)
# yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on sih_quadx: Mp 1.90 % Ts 1.847 s on a 90 deg step in simulate --airframe
controller: smc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on tuning (30.0
  s) + step (60.0 s), PX4 airframe sih_quadx with PX4''s inner loop (outer SMC at
  100 Hz, as simulate --airframe), normalized eq. (45) score (sum of the flights)
  1437.3966; yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on
  sih_quadx: Mp 1.90 % Ts 1.847 s on a 90 deg step in simulate --airframe'
gains:
  a1: 1.4956608291743918
  a2: 6.930074579719254
  k2: 1.4956608291743918
  b1x: 3.1856443324125587
  b2x: 1.2374085161203896
  b1y: 3.9385677638497882
  b2y: 1.0322890824501052
  c_x: 3.0789953512140706
  c_y: 1.8496428476220546
  b3: 3.592167052849674
  b4: 3.572938410366
  a3: 9.502946823187566
  k5: 0.09684936270575639
  k6: 0.08399497674913858
  a4: 1.5
  k7: 0.25
  k8: 0.11249999999999999
  k4: 0.3465037289859627
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
