# jMAVSim's default quadrotor ("Iris-like" in PX4's docs; its numbers are Table 5's):
# mass 0.8 kg, arm 0.33/2 m, 4 N / 0.05 N m per rotor, dragMove 0.01.
# PX4 flies it through its mixer and thrust curve, so the node maps the SMC's force
# with the hover thrust it reads (MPC_THR_HOVER, PX4 default 0.5 for this airframe).
name: jmavsim_iris
description: "jMAVSim default quad (PX4 airframe 10017 iris); thrust mapped through MPC_THR_HOVER"
vehicle:
  mass: 0.8
  arm_length: 0.165
  Jx: 0.005
  Jy: 0.005
  Jz: 0.009
  K1: 0.01
  K2: 0.0
  T_max: 4.0
  Q_max: 0.05
  pwm_max: 2000.0
  pwm_min: 1000.0
thrust_model: hover
hover_thrust: 0.5
hover_param: MPC_THR_HOVER
# EKF2's output velocity disagrees with its position for seconds after a manoeuvre (jMAVSim's GPS
# is 200 ms late where EKF2_GPS_DELAY says 110 ms; SIH's EKF2 corrections): the node blends the
# velocity towards the position's rate of change (NodeConfig.velocity_blend_s; docs/px4-sitl.md)
velocity_blend_s: 0.1
# EKF2's horizontal position error on jMAVSim's late GPS (200 ms, EKF2_GPS_DELAY 110 ms) as
# second-order responses to EKF2's velocity, fitted on PX4 SITL logs against the ground truth
# (scripts/px4_estimate_error.py, two terms, over 9 jMAVSim flights' x and y: 0.120 m RMS raw,
# 0.025 m with the model; docs/px4-sitl.md); the node adds it back
ekf_position_error:
  gain_s: 0.135
  wn_rad_s: 3.0
  zeta: 0.8
  slow_gain_s: -0.036
  slow_wn_rad_s: 0.5
  slow_zeta: 0.3
  # the climb: EKF2's altitude up to 0.98 m behind the vehicle at 13 m/s; fitted on 10 jMAVSim SITL logs of
  # 2026-12-22 (px4_smc.logs.estimate_error.fit_down_error): 0.36 m RMS raw, 0.04-0.07 m with the term
  down_gain_s: 0.105
  down_wn_rad_s: 2.0
  down_zeta: 1.0
# How PX4 follows the SMC yaw reference (px4_smc.offboard.laws.build_yaw_reference; docs/px4-sitl.md):
# the reference's model may use PX4's whole yaw authority at hover, (1 - MPC_THR_HOVER) / tau_Y's 0.1 = 5 times
# the paper's range, and the yaw-rate feed-forward leads the model's rate by what PX4's P-only yaw-rate loop
# needs for the model's acceleration: 1 / (MC_YAWRATE_P 0.2 x 19.6 rad/s^2 per unit of yaw torque on this
# allocation) = 0.26 s, plus the 2 Hz yaw-torque filter's 0.08 s. Chosen by scripts/tune_yaw_reference.py
# (--authority 3.5 5 4 --rate-lead 0.2 0.35 4 --a4 2 2.8 5, Mp <= 1 %, margin 0.6) at a grid point whose
# neighbours all pass: Mp 0.00 % Ts 2.117 s on the 90 deg step on the fake jMAVSim (2.420 s before).
yaw_authority: 5.0
yaw_rate_lead_s: 0.3
