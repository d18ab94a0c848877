# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 11005.6477 (xy 7039.3746, z 3966.2731, yaw 0.0000)
#   step: 775.1855 (xy 508.9030, z 266.2825, yaw 0.0000)
# k1 (eq. 10's floor k1' = max(k1, b1 |e| + b2 |e_dot|); section 2.4.2 fixes it at 0.001, as the PSO did here)
# raised by hand to 1.5 (2026-12-22): near the target b1 |e| vanishes and inside the boundary layer the x/y
# law's restoring term is k1' s / epsilon, so the step's last centimetres crept in (docs/campaigns.md). On the
# robustness campaign's 500 samples (seed 1) k1 0.001 / 1.5 / 2.0 / 2.5 met the targets on 31.8 / 35.8 /
# 38.8 / 40.0 %, and on 500 held-out samples (seed 7) 0.001 / 1.5 / 2.0 on 28.0 / 31.8 / 32.4 %, where 2.0
# left over 5 % of the flights' x unsettled (x Mp p95 14 %); 1.5 is the largest without that. A PSO with k1
# free in [0.001, 3] (the same space and budget) ended at k1 0.024 and 26.6 %.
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
  k1: 1.5
  k3: 0.1
  k_ob: 5.0
