# smc gains tuned by PSO (section 2.4); dependent gains derived from section 2.2.
# eq. (45) score 1278.7507 (xy 375.7091, z 520.5030, yaw 382.5386)
#   tuning: 668.1778 (xy 183.7641, z 249.6221, yaw 234.7916)
#   step: 610.5730 (xy 191.9450, z 270.8809, yaw 147.7470)
controller: smc
source: 'PSO (px4-smc tune): 100 iterations x 30 particles, seed 0, on tuning (30.0
  s) + step (60.0 s), PX4 airframe jmavsim_iris with PX4''s inner loop (outer SMC
  at 100 Hz, as simulate --airframe), normalized eq. (45) score (sum of the flights)
  1278.7507'
gains:
  a1: 3.5374797539915726
  a2: 6.564181852002137
  k2: 3.5374797539915726
  b1x: 1.126593662756955
  b2x: 2.4030885751564277
  b1y: 1.9848009876998411
  b2y: 2.9915888597618854
  c_x: 4.105548038371286
  c_y: 1.0903492263698977
  b3: 7.349353681891393
  b4: 0.6368566765675429
  a3: 9.502946823187566
  k5: 0.09684936270575639
  k6: 0.02545302325731472
  a4: 1.9074006107785684
  k7: 0.489545604063767
  k8: 0.08583302748503556
  k4: 0.3282090926001069
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
