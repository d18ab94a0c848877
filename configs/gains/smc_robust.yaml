# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 11005.6477 (xy 7039.3746, z 3966.2731, yaw 0.0000)
#   step: 775.1855 (xy 508.9030, z 266.2825, yaw 0.0000)
controller: smc
source: 'PSO (px4-smc tune): 40 iterations x 30 particles, seed 0, on step (39.5 s),
  and robustness x 10 sampled-plant flights (seed 1000), ekf-like noise, targets score
  (x Mp <= 4.5 %, Ts <= 2.4 s; y Mp <= 4.5 %, Ts <= 2.4 s; z Mp <= 3.1 %, Ts <= 3.311
  s, 2 % band) (sum of the flights) 11005.6477'
gains:
  a1: 1.1840427256873476
  a2: 6.697237267553001
  k2: 1.1840427256873476
  b1x: 3.2386033248819084
  b2x: 1.120501111341997
  b1y: 4.120163206648928
  b2y: 0.9965997728444428
  c_x: 2.479645179801162
  c_y: 1.944631732248781
  b3: 3.2701994659147986
  b4: 3.6746425750370624
  a3: 9.504521708119407
  k5: 0.09713596000589975
  k6: 0.025457241483886284
  a4: 1.927070527282998
  k7: 0.49228130538101617
  k8: 0.08671817372773491
  k4: 0.3348618633776501
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
