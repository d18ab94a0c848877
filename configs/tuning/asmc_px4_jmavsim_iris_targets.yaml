# PSO search space for the adaptive SMC's adaptation through PX4's inner loop on jmavsim_iris (issue 18: the
# ASMC flown through PX4), with the objective and budget of the SMC's jMAVSim set
# (configs/tuning/smc_px4_jmavsim_iris_targets.yaml): the step scenario cut before the yaw step, once on time
# and once with the outer law 30 ms late, ekf-like noise, issue 13's step targets (x, y Ts designed for 2.5 s),
# 100 iterations x 30 particles, seed 0. Every particle flies as `px4-smc simulate step --airframe jmavsim_iris
# --controller asmc` (the compiled PX4 loop, tests/test_fast_rollout.py).
#   px4-smc tune --controller asmc --space configs/tuning/asmc_px4_jmavsim_iris_targets.yaml --noise ekf-like \
#       --iterations 100 --out configs/gains/asmc_px4_jmavsim_iris.yaml
#   python scripts/tune_yaw_reference.py --controller asmc --airframe jmavsim_iris \
#       --gains configs/gains/asmc_px4_jmavsim_iris.yaml ... --out configs/gains/asmc_px4_jmavsim_iris.yaml
# As configs/tuning/asmc.yaml does with the tuned SMC: the surfaces and the gains of Table 7's structure are the
# SMC's PX4 set for this airframe (configs/gains/smc_px4_jmavsim_iris.yaml), fixed; c_x, c_y are the ceilings of
# the adapted reaching gains. Only the outer adaptation flies here: the attitude is PX4's loop, and the yaw
# reference (a4, k7, gamma_yaw) is tuned apart, as for the SMC.
controller: asmc
airframe: jmavsim_iris            # configs/px4_airframes/jmavsim_iris.yaml
outer_rate: 100.0       # Hz: the node's telemetry rate (px4-smc fly --rate, default 100)
flights:
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s, yaw at 40 s (cut)
    duration: 39.5
  - scenario: step
    duration: 39.5
    delay: 0.03
score: targets
settling_band: 0.02
targets:                # as smc_px4_jmavsim_iris_targets.yaml
  x: {overshoot_pct: 4.5, settling_time_s: 2.5}
  y: {overshoot_pct: 4.5, settling_time_s: 2.5}
  z: {overshoot_pct: 3.0, settling_time_s: 4.0}
fixed:
  epsilon: 0.5          # eq. (11); also the adaptation's boundary layer
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
  # the law's chattering design, as configs/tuning/asmc.yaml (not tuned; no extra x/y switching gain)
  gamma_xy: 0.0
  k_xy_max: 0.0
  c_floor: 0.2
  k_floor: 0.3
  # not flown here (PX4's attitude loop): configs/gains/asmc_tuned.yaml's
  gamma_att: 7.186302125351036
  gamma_yaw: 6.735595349022249
  # configs/gains/smc_px4_jmavsim_iris.yaml's
  a1: 1.4
  a2: 6.919390674768408
  b1x: 3.047159757381532
  b2x: 1.2634290200140732
  b1y: 3.8032072451139003
  b2y: 1.1502517032363127
  c_x: 2.596852202500518
  c_y: 1.9004971810058462
  b3: 4.153679092264579
  b4: 3.490407054453609
  a3: 9.502946823187566
  k5: 0.09684936270575639
  a4: 2.9
  k7: 0.1
bounds:                 # configs/tuning/asmc.yaml's
  gamma_z: [0.0, 20.0]
  k_z_max: [0.0, 5.0]
  gamma_c: [0.0, 20.0]  # 1/m^2: ch_dot = gamma_c s^2
  leak: [0.05, 5.0]     # 1/s, inside the layer
start:                  # particle 0: configs/gains/asmc_tuned.yaml
  gamma_z: 11.085262136340853
  k_z_max: 1.3726285390310238
  gamma_c: 3.9081725097496745
  leak: 2.1920748017479506
