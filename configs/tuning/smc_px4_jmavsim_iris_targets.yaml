# PSO search space for the outer SMC through PX4's inner loop on jmavsim_iris, scored against the PX4 SITL
# issue's (13) step targets instead of eq. (45): every particle flies the step scenario as
# `px4-smc simulate step --airframe jmavsim_iris` (the calibrated fake vehicle's loop, compiled), once on
# time and once with the outer law 30 ms late (a margin for what the fake does not model: EKF2's lag on
# jMAVSim's 200 ms GPS), and scores 200 per target met less its distance to it (tuning/score.py,
# targets_score). Ts in a 2 % band, as jMAVSim is judged.
#   px4-smc tune --controller smc --space configs/tuning/smc_px4_jmavsim_iris_targets.yaml --noise ekf-like \
#       --iterations 100 --out configs/gains/smc_px4_jmavsim_iris.yaml
#   python scripts/tune_yaw_reference.py --airframe jmavsim_iris --gains configs/gains/smc_px4_jmavsim_iris.yaml \
#       --a4 2.4 3.0 7 --k7 0.085 0.115 7 --margin 0.87 --out configs/gains/smc_px4_jmavsim_iris.yaml
# The shipped jMAVSim set (2026-12-22). It flies on PX4 SITL as on the fake since the node adds EKF2's
# position error back (the jmavsim_iris profile's ekf_position_error); before that PX4's ground truth
# overshot 6.5-10 % behind EKF2's lagging estimate (docs/px4-sitl.md).
controller: smc
airframe: jmavsim_iris            # configs/px4_airframes/jmavsim_iris.yaml
outer_rate: 100.0       # Hz: the node's telemetry rate (px4-smc fly --rate, default 100)
# cut before the yaw step at 40 s: this loop flies PX4's yaw on the scenario's yaw, not the node's yaw
# reference and tilt at the setpoint's yaw, and its 19 % yaw overshoot would push x and y out of the 2 %
# band (their Ts read 26 s); the node flies the yaw turn apart (docs/px4-sitl.md)
flights:
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s, yaw at 40 s
    duration: 39.5
  - scenario: step
    duration: 39.5
    delay: 0.03
score: targets
settling_band: 0.02
# issue 13's jMAVSim targets, x and y Ts designed for 2.5 s instead of 3.0: with 3.0 the swarm stops at
# 2.8-2.9 s on this loop (fake vehicle x 2.83 / y 3.06 s) and PX4 SITL adds EKF2's lag on top (yaw is
# PX4's loop on the yaw reference, tuned apart)
targets:
  x: {overshoot_pct: 4.5, settling_time_s: 2.5}
  y: {overshoot_pct: 4.5, settling_time_s: 2.5}
  z: {overshoot_pct: 3.0, settling_time_s: 4.0}
fixed:                  # section 2.4.2
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
  # The attitude SMC's gains do not fly here (PX4's attitude loop does; the yaw reference's a4, k7 are
  # scripts/tune_yaw_reference.py's, written into the gain file after this tuning).
  a3: 9.502946823187566
  k5: 0.09684936270575639
  a4: 2.5
  k7: 0.1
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
start:                  # particle 0: configs/gains/smc_px4_jmavsim_iris.yaml (smc_tuned.yaml's outer gains)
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
