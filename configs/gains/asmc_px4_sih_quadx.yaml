# asmc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# eq. (45) score 1434.5856 (xy 490.7168, z 498.0066, yaw 445.8622)
#   tuning: 719.4449 (xy 193.4670, z 233.1359, yaw 292.8420)
#   step: 715.1407 (xy 297.2498, z 264.8707, yaw 153.0202)
# The surfaces, Table 7's other gains and the yaw reference's a4, k7 are configs/gains/smc_px4_sih_quadx.yaml's
# (fixed in configs/tuning/asmc_px4_sih_quadx.yaml); the PSO moved the outer adaptation (gamma_z, k_z_max,
# gamma_c, leak) with that set's objective and budget (the SMC set: 1437.3966). The floors are the law's
# (c_floor 0.2, k_floor 0.3); gamma_att, gamma_yaw are asmc_tuned.yaml's and do not fly against PX4 (PX4's
# attitude loop; the yaw reference is the SMC's yaw law, px4_smc.offboard.laws.build_yaw_reference).
controller: asmc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on tuning (30.0
  s) + step (60.0 s), PX4 airframe sih_quadx with PX4''s inner loop (outer ASMC at
  100 Hz, as simulate --airframe), normalized eq. (45) score (sum of the flights)
  1434.5856'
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
  k6: 0.08562179077384156
  a4: 1.5
  k7: 0.25
  k8: 0.11249999999999999
  k4: 0.3532148103832443
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
  gamma_xy: 0.0
  k_xy_max: 0.0
  gamma_z: 9.689713372244706
  k_z_max: 0.814741281512101
  gamma_c: 1.5171476392314953
  c_floor: 0.2
  gamma_att: 7.186302125351036
  gamma_yaw: 6.735595349022249
  k_floor: 0.3
  leak: 2.8773416452884617
