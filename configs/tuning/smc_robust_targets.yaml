# The SMC's search space for a tuning against the robustness campaign's targets (issue 15): instead of
# eq. (45), every flight scores 200 per target met less its distance to it (tuning/score.py,
# targets_score), so the swarm is driven by what the campaign counts. For
#   px4-smc tune --controller smc --space configs/tuning/smc_robust_targets.yaml \
#       --plants robustness:10 --noise ekf-like --iterations 40
# (every particle flies the nominal step and 10 sampled plants of the robustness campaign, drawn apart
# from the campaign's own samples). The flights are cut before the yaw step at 40 s, as the campaign's.
controller: smc
flights:
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s (yaw at 40 s, cut)
    duration: 39.5
score: targets
settling_band: 0.02
targets:                # configs/campaigns/robustness.yaml's (issue 4's step targets)
  x: {overshoot_pct: 4.5, settling_time_s: 2.4}
  y: {overshoot_pct: 4.5, settling_time_s: 2.4}
  z: {overshoot_pct: 3.1, settling_time_s: 3.311}
fixed:                  # section 2.4.2
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
bounds:                 # Table 7 lies inside every range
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
  a3: [4.0, 12.0]       # 1/s, roll/pitch surfaces (eq. 21, 26)
  k5: [0.02, 0.15]      # eq. (22), (27); > 0. Inside the boundary layer k5 / epsilon is the
                        # roll/pitch stiffness (pole 2 sqrt2 l Tmax k5 / (J epsilon)); above 0.05
                        # tau_R, tau_P saturate outside the layer, so larger k5 stiffens, not speeds up
  a4: [1.5, 4.0]        # 1/s, yaw surface (eq. 31)
  k7: [0.2, 1.0]        # eq. (32); > 0; likewise k7 / epsilon for yaw, tau_Y saturating at 0.1
# a3 and a4 are kept near Table 7 on purpose: with a3 up to 30 and k7 up to 2, and only the 2.4.2
# flight in the objective, the PSO found gains that tumble in yaw on step.yaml. With k5 in
# [0.02, 0.08] and k7 in [0.2, 0.5] the same budget ended at k5 = 0.056 and score 1646.8 (x/y
# overshooting 21 % / 11 %); with these ranges it ends at k5 = 0.097 and 1734.5
# (docs/paper-deviations.md, PSO tuning).
start:                  # particle 0: the shipped tuned gains (configs/gains/smc_tuned.yaml)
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
  a3: 9.502946823187566
  k5: 0.09684936270575639
  a4: 1.9074006107785684
  k7: 0.489545604063767
