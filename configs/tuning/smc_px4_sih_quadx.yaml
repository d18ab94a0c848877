# PSO search space for the outer SMC flown through PX4's inner loop on the PX4 SITL airframe sih_quadx
# (issue 13, item 7): every particle flies as `px4-smc simulate --airframe sih_quadx` (and so as
# `px4-smc fly --airframe sih_quadx` in lockstep, docs/px4-sitl.md): the airframe's vehicle, PX4's attitude
# + rate loop with its logged parameters, PX4's allocation, rotor lag and drag, the outer SMC built
# for the node's profile of the airframe at the telemetry rate, its thrust through the node's model.
#   px4-smc tune --controller smc --space configs/tuning/smc_px4_sih_quadx.yaml --executor serial \
#       --out configs/gains/smc_px4_sih_quadx.yaml
controller: smc
airframe: sih_quadx            # configs/px4_airframes/sih_quadx.yaml
outer_rate: 100.0       # Hz: the node's telemetry rate (px4-smc fly --rate, default 100)
flights:                # as smc.yaml: a particle flies both, its score is the sum of their eq. (45) scores
  - scenario: tuning    # section 2.4.2: 0 -> (4, 4, -20) m, yaw 0 -> 90 deg, all at t = 0
    duration: 30.0
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s, yaw at 40 s (60 s)
score: normalized       # as smc.yaml (docs/paper-deviations.md, "PSO tuning")
fixed:                  # section 2.4.2
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
  # The attitude SMC's gains do not fly here (PX4's attitude loop does, and yaw is PX4's); fixed at
  # configs/gains/smc_tuned.yaml's values so the file is a complete SMC gain set (k6, k8 derived).
  a3: 9.502946823187566
  k5: 0.09684936270575639
  a4: 1.9074006107785684
  k7: 0.489545604063767
bounds:                 # smc.yaml's ranges for the outer law's gains
  a1: [0.5, 10.0]       # 1/s, x/y sliding surface (eq. 7)
  a2: [0.5, 20.0]       # 1/s, z sliding surface (eq. 15)
  b1x: [0.0, 5.0]       # eq. (10)
  b2x: [0.0, 5.0]
  b1y: [0.0, 5.0]
  b2y: [0.0, 5.0]
  c_x: [0.01, 5.0]      # 1/s, eq. (9); > 0 (section 2.2)
  c_y: [0.01, 5.0]
  b3: [0.0, 10.0]       # eq. (17)
  b4: [0.0, 5.0]
start:                  # particle 0: configs/gains/smc_tuned.yaml (the default fly flew before)
  a1: 1.175190643028776
  a2: 6.837214495043334
  b1x: 3.173574820134156
  b2x: 1.1629800133905215
  b1y: 4.109182518625834
  b2y: 0.9867952556223333
  c_x: 2.439460133073608
  c_y: 1.891095789104922
  b3: 3.3667962604956094
  b4: 3.6553231770285906
