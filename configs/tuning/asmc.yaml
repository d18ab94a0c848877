# PSO search space for the adaptive SMC (px4_smc/control/asmc.py, docs/adaptive-smc.md). The SMC's
# objective and budget (configs/tuning/smc.yaml: the same two flights and normalized eq. 45 score;
# `px4-smc tune --controller asmc` runs 100 iterations x 30 particles, seed 0, as for the SMC).
# The sliding surfaces and the gains of Table 7's structure are the tuned SMC's
# (configs/gains/smc_tuned.yaml), fixed: the ASMC differs from the SMC only by the adaptation, which the
# PSO moves. The dependent gains of section 2.2 (k2, k4, k6, k8) are derived for every particle.
controller: asmc
flights:
  - scenario: tuning
    duration: 30.0
  - scenario: step
score: normalized
fixed:
  epsilon: 0.5          # eq. (11); also the adaptation's boundary layer
  k1: 0.001
  k3: 0.1
  k_ob: 5.0             # the observers as the SMC's
  # The floors are a design choice for chattering, not tuned: the objective flies noise-free, where a
  # higher floor costs nothing, and the floors are what the law runs on near the surface (hover, noise).
  c_floor: 0.2          # x/y reaching gains ch in [0.2 c, c]
  k_floor: 0.3          # attitude switching gains in [0.3 k5, k5], [0.3 k7, k7]
  # No extra x/y switching gain: with one (the PSO's 2.45 m/s^2 when free) the flower locks into a
  # +-50 deg pitch limit cycle, |s| outside the layer keeping the gain at its ceiling (the attitude loop's
  # lag breaks assumption A1 of docs/adaptive-smc.md); the noise-free tuning flights never excite it.
  gamma_xy: 0.0
  k_xy_max: 0.0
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
start:                  # particle 0: the law's defaults (px4_smc.control.asmc.AsmcGains)
  gamma_z: 2.0
  k_z_max: 2.0
  gamma_c: 2.0
  gamma_att: 0.5
  gamma_yaw: 0.5
  leak: 0.5
# Measured alternatives, same objective and budget (docs/adaptive-smc.md): x/y extra switching gain free:
# score 1740.15 (the flower's limit cycle above); the SMC's free gains also free,
# particle 0 = the tuned SMC: score 1740.36 but y Mp 2.4 % against the SMC's 1.3 % on the step;
# the same with a uniform initial swarm (22 free gains): 1124.3.
