# asmc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# targets score 10879.2944 (xy 6859.1138, z 4020.1806, yaw 0.0000)
#   step: 867.3529 (xy 505.4804, z 361.8726, yaw 0.0000)
# Three gains set by hand after the PSO (2026-12-22, docs/campaigns.md "The robust ASMC, re-set"):
# k1 0.001 -> 1.5 (eq. 10's floor, as in smc_robust.yaml: the x/y step's last centimetres crept in),
# leak 0.128 -> 0 (the relaxation let ch_x, ch_y fall to their floor in a gusty hold, and x/y left the band) and
# k_z_max 3.63 -> 1.0 (the extra z gain at its ceiling braked the climb at zero collective, where a small x/y
# demand became a large tilt). Robustness campaign, 500 samples (seed 1) / 500 held-out (seed 7), targets met and
# x / y / z Ts p95 (s): PSO's set 32.2 % 23.4 / 23.7 / 3.17; this set 38.4 % 3.38 / 3.54 / 3.38 and
# 31.8 % 3.84 / 3.85 / 3.37 (the tuned SMC: 26.2 % 3.48 / 6.17 / 3.59 and 22.0 % 5.17 / 9.79 / 3.57). k_z_max 0.5
# passes both too (36.6 % / 29.2 %); 1.5 leaves x unsettled on the held-out samples (x Ts p95 8.62 s).
controller: asmc
source: 'PSO (px4-smc tune): 40 iterations x 30 particles, seed 0, on step (39.5 s),
  and robustness x 10 sampled-plant flights (seed 1000), ekf-like noise, targets score
  (x Mp <= 4.5 %, Ts <= 2.4 s; y Mp <= 4.5 %, Ts <= 2.4 s; z Mp <= 3.1 %, Ts <= 3.311
  s, 2 % band) (sum of the flights) 10879.2944'
gains:
  a1: 1.175190643028776
  a2: 6.837214495043334
  k2: 1.175190643028776
  b1x: 3.173574820134156
  b2x: 1.1629800133905215
  b1y: 4.109182518625834
  b2y: 0.9867952556223333
  c_x: 2.439460133073608
  c_y: 1.891095789104922
  b3: 3.3667962604956094
  b4: 3.6553231770285906
  a3: 9.502946823187566
  k5: 0.09684936270575639
  k6: 0.02545302325731472
  a4: 1.9074006107785684
  k7: 0.489545604063767
  k8: 0.08583302748503556
  k4: 0.3418607247521667
  epsilon: 0.5
  k1: 1.5
  k3: 0.1
  k_ob: 5.0
  gamma_xy: 0.0
  k_xy_max: 0.0
  gamma_z: 0.8538390102027699
  k_z_max: 1.0
  gamma_c: 12.251143995507407
  c_floor: 0.2
  gamma_att: 0.4520804264120757
  gamma_yaw: 14.378451190376493
  k_floor: 0.3
  leak: 0.0
