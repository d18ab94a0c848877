# The SMC's search space for a robust tuning: configs/tuning/smc.yaml with the shipped tuned gains as
# particle 0, for `px4-smc tune --controller smc --space configs/tuning/smc_robust.yaml
# --plants robustness:6 --noise ekf-like` (every particle also flies 6 sampled plants of the robustness
# campaign, drawn apart from the campaign's own samples).
controller: smc
flights:                # a particle flies both; its score is the sum of their eq. (45) scores
  - scenario: tuning    # section 2.4.2: 0 -> (4, 4, -20) m, yaw 0 -> 90 deg, all at t = 0
    duration: 30.0      # s; the 20 s of the scenario file cannot hold the ITAE window
                        # [2 Ts, 2 Ts + 10] for Ts > 5 s; 30 s holds it for every Ts <= 10 s,
                        # beyond which the Ts score is < 5 % of its maximum anyway
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s, yaw at 40 s (60 s);
                        # the 2.4.2 flight alone never sees an x/y or yaw step from hover
score: normalized        # eq. (45) per criterion without its 1/(sigma sqrt(2 pi)) factor (0..100 each);
                        # `literal` sums eq. (45) as printed, where OsUs_z alone (max 79.8) outweighs
                        # the whole x+y part (max 6.5) and the PSO trades x/y away for z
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
