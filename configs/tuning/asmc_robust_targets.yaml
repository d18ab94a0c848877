# The adaptive SMC's search space for a tuning against the robustness campaign's targets (issue 18's
# campaign target), as configs/tuning/smc_robust_targets.yaml for the SMC: the adaptation's gains move, its
# floors stay (they are the law's chattering design, asmc.yaml), the surfaces and ceilings are the SMC's tuned gains.
#   px4-smc tune --controller asmc --space configs/tuning/asmc_robust_targets.yaml \
#       --plants robustness:10 --noise ekf-like --iterations 40
controller: asmc
flights:
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s (yaw at 40 s, cut)
    duration: 39.5
score: targets
settling_band: 0.02
targets:                # configs/campaigns/robustness.yaml's (issue 4's step targets)
  x: {overshoot_pct: 4.5, settling_time_s: 2.4}
  y: {overshoot_pct: 4.5, settling_time_s: 2.4}
  z: {overshoot_pct: 3.1, settling_time_s: 3.311}
fixed:
  epsilon: 0.5          # eq. (11); also the adaptation's boundary layer
  k1: 0.001
  k3: 0.1
  k_ob: 5.0             # the observers as the SMC's
  # The floors are a design choice for chattering, not tuned: the objective flies noise-free, where a
  # higher floor costs nothing, and the floors are what the law runs on near the surface (hover, noise).
  # No extra x/y switching gain: with one (the PSO's 2.45 m/s^2 when free) the flower locks into a
  # +-50 deg pitch limit cycle, |s| outside the layer keeping the gain at its ceiling (the attitude loop's
  # lag breaks assumption A1 of docs/adaptive-smc.md); the noise-free tuning flights never excite it.
  gamma_xy: 0.0
  k_xy_max: 0.0
  c_floor: 0.2          # x/y reaching gains ch in [0.2 c, c]
  k_floor: 0.3          # attitude switching gains in [0.3 k5, k5], [0.3 k7, k7]
  # the tuned SMC's (configs/gains/smc_tuned.yaml); c_x, c_y, k5, k7 are the ceilings of the adapted gains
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
bounds:                 # the adaptation (px4_smc.control.asmc.AsmcGains)
  gamma_z: [0.0, 20.0]
  k_z_max: [0.0, 5.0]
  gamma_c: [0.0, 20.0]  # 1/m^2: ch_dot = gamma_c s^2
  gamma_att: [0.0, 20.0]  # 1/rad: k5_dot = gamma_att |s|
  gamma_yaw: [0.0, 20.0]
  leak: [0.05, 5.0]     # 1/s, inside the layer
start:                  # particle 0: configs/gains/asmc_tuned.yaml
  gamma_z: 11.085262136340853
  k_z_max: 1.3726285390310238
  gamma_c: 3.9081725097496745
  gamma_att: 7.186302125351036
  gamma_yaw: 6.735595349022249
  leak: 2.1920748017479506
