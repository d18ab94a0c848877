# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# eq. (45) score 1734.5083 (xy 591.8152, z 547.7626, yaw 594.9306)
#   tuning: 863.1041 (xy 293.2842, z 273.3510, yaw 296.4689)
#   step: 871.4042 (xy 298.5310, z 274.4115, yaw 298.4617)
# yaw reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris: Mp 0.57 % Ts 2.242 s on a 90 deg step in simulate --airframe
controller: smc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on tuning (30.0
  s) + step (60.0 s), normalized eq. (45) score (sum of the flights) 1734.5083; yaw
  reference a4, k7 (k8 from a4) by scripts/tune_yaw_reference.py on jmavsim_iris:
  Mp 0.57 % Ts 2.242 s on a 90 deg step in simulate --airframe'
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
  a4: 2.5
  k7: 0.1
  k8: 0.11249999999999999
  k4: 0.3418607247521667
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
