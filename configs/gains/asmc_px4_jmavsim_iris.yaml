# asmc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 1791.6376 (xy 1038.0043, z 753.6334, yaw 0.0000)
#   step: 675.3860 (xy 299.0138, z 376.3723, yaw 0.0000)
# The surfaces, Table 7's other gains and the yaw reference's a4, k7 are configs/gains/smc_px4_jmavsim_iris.yaml's
# (fixed in configs/tuning/asmc_px4_jmavsim_iris_targets.yaml, a1 = k2 = 1.4 as set there by hand); the PSO moved
# the outer adaptation (gamma_z, k_z_max, gamma_c, leak) with that set's objective and budget. The floors are the
# law's (c_floor 0.2, k_floor 0.3); gamma_att, gamma_yaw are asmc_tuned.yaml's and do not fly against PX4 (PX4's
# attitude loop; the yaw reference is the SMC's yaw law, px4_smc.offboard.laws.build_yaw_reference).
# The x/y targets part scores 1038 against the SMC set's 1313 on this loop. Flown in the rollout (ekf-like noise,
# seed 0), on time both sets meet the x/y targets (x 1.45 / y 2.42 s against 1.45 / 2.28 s); 30 ms late both
# overshoot x and y by 8.4-8.9 %, and the ASMC settles x in 3.28 s against 2.93 s (y 2.18 against 3.12 s).
# On the fake vehicle (fly --airframe jmavsim_iris) it meets issue 13's targets: docs/adaptive-smc.md.
controller: asmc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on step (39.5
  s) + step (39.5 s, outer loop 0.03 s late), ekf-like noise, PX4 airframe jmavsim_iris
  with PX4''s inner loop (outer ASMC at 100 Hz, as simulate --airframe), targets score
  (x Mp <= 4.5 %, Ts <= 2.5 s; y Mp <= 4.5 %, Ts <= 2.5 s; z Mp <= 3 %, Ts <= 4 s,
  2 % band) (sum of the flights) 1791.6376'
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
  gamma_xy: 0.0
  k_xy_max: 0.0
  gamma_z: 8.81306309136059
  k_z_max: 1.6500798738405809
  gamma_c: 1.9374054990299725
  c_floor: 0.2
  gamma_att: 7.186302125351036
  gamma_yaw: 6.735595349022249
  k_floor: 0.3
  leak: 2.5971832460910083
