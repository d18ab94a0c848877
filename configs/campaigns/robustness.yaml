# Issue 15: how robust is each controller over the vehicles, winds and sensors one might really have?
# The plant is sampled, each law keeps its model of the Table 5 vehicle; every controller flies the
# same 500 samples (common random numbers).
name: robustness
description: >-
  The step scenario (section 3.1.1) on a plant that is not Table 5: mass +-25 %, inertia +-30 %,
  thrust constant +-10 %, drag x0.5-2, a steady wind of 0-10 m/s from any direction with
  Gauss-Markov gusts of 0-2 m/s std, and sensor noise x1-3, the laws keeping their Table 5 model.
samples: 500
seed: 1
scenarios: [step]
# cut before the yaw step at 40 s: in a wind the 90 deg yaw turn pushes x/y off the hold point, and the
# x/y settling time would be that turn's disturbance, not the x/y step's (24.5 s after the step at 15 s)
duration: 39.5
# the shipped tuned sets, and the SMC's and ASMC's robust sets (configs/gains/*_robust.yaml: tuned against
# these targets on 10 sampled plants drawn with another seed, configs/tuning/*_robust_targets.yaml)
controllers: [smc, asmc, pid-position, pid-rate, {controller: smc, gains: robust}, {controller: asmc, gains: robust}]
# ekf: the Table 1 sensor chain and the EKF, on the compiled rollout (~600x real time per core);
# ekf-like (the true state plus Gauss-Markov noise with the EKF's measured error, NoiseSpec.ekf_like()
# x noise, ~1500x) is the proxy the campaigns flew before the EKF was compiled; docs/campaigns.md
# compares the two
estimator: ekf
parameters:
  mass: {uniform: [0.75, 1.25]}          # x Table 5
  inertia: {uniform: [0.70, 1.30]}       # x Table 5 (Jx, Jy, Jz together)
  thrust: {uniform: [0.90, 1.10]}        # x T_max
  drag: {uniform: [0.5, 2.0]}            # x K1 and K2
  wind_speed: {uniform: [0.0, 10.0]}     # m/s, horizontal
  wind_direction: {uniform: [0.0, 360.0]}  # deg, where it blows to
  gust: {uniform: [0.0, 2.0]}            # m/s, N-DEV and E-DEV
  noise: {uniform: [1.0, 3.0]}           # x the NoiseSpec std
# the project's step targets (issue 4; report.py): z Ts <= 1.3 x the minimum-time 20 m climb of the
# Table 5 vehicle (2.547 s)
targets:
  x: {overshoot_pct: 4.5, settling_time_s: 2.4}
  y: {overshoot_pct: 4.5, settling_time_s: 2.4}
  z: {overshoot_pct: 3.1, settling_time_s: 3.311}
