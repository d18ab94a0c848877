# pid-position gains tuned by PSO (section 2.4).
# eq. (45) score 1226.1237 (xy 437.1821, z 235.0320, yaw 553.9097)
#   tuning: 606.9397 (xy 216.7628, z 117.3021, yaw 272.8748)
#   step: 619.1840 (xy 220.4192, z 117.7299, yaw 281.0349)
controller: pid-position
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on tuning (30.0
  s) + step (60.0 s), normalized eq. (45) score (sum of the flights) 1226.1237'
gains:
  kp_x: 5.978195351522216
  ki_x: 0.7908600760914087
  kd_x: 4.418013191859703
  kp_y: 6.277565948279501
  ki_y: 0.8228936615538142
  kd_y: 3.377841837838677
  kp_z: 9.608223789464247
  ki_z: 2.3122653166511276
  kd_z: 6.725737417132642
  kp_yaw: 0.6312758532177625
  ki_yaw: 0.2827400413952316
  kd_yaw: 0.41040762390928676
  kp_pitch: 0.9434327303984298
  ki_pitch: 1.3588395263569064
  kd_pitch: 0.1519434407280057
  kp_roll: 0.9927402493489615
  ki_roll: 1.2296316364114446
  kd_roll: 0.13478958939571017
  tilt_max_deg: 50.0
