# PSO search space for the PID-rate baseline (Figure 3, Table 9), section 2.4.
# PID has no stability conditions: a particle that diverges or never settles scores 0.
# Units as docs/paper-deviations.md, "PID baselines": x, y, z output a velocity setpoint
# (kp 1/s, ki 1/s^2, kd -); vx, vy, vz output m/s^2 (kp 1/s, ki 1/s^2, kd -); roll, pitch,
# yaw act on rad and output tau_R, tau_P (+-0.05), tau_Y (+-0.1).
controller: pid-rate
flights:                # as configs/tuning/smc.yaml: the same objective for every controller
  - scenario: tuning    # section 2.4.2, every axis steps at t = 0
    duration: 30.0
  - scenario: step      # section 3.1.1, the steps one after the other from hover
score: normalized
fixed:
  tilt_max_deg: 50.0    # section 2.1
  vel_max_xy: 20.0      # section 2.1
  vel_max_z: 10.0       # section 2.1
  vel_d_cutoff_hz: 5.0  # PX4 MPC_VELD_LP default
# Section 2.4.1: particle 0 starts at PX4's multicopter defaults (v1.14 parameter reference),
# which have this structure already: MPC_XY_P 0.95, MPC_Z_P 1.0 (no position I or D);
# MPC_XY_VEL_P/I/D_ACC 1.8 / 0.4 / 0.2, MPC_Z_VEL_P/I/D_ACC 4.0 / 2.0 / 0.0; attitude as
# configs/tuning/pid_position.yaml (angle P x rate P as kp, rate P as kd, rate I x angle P as ki).
start:
  kp_x: 0.95
  ki_x: 0.0
  kd_x: 0.0
  kp_y: 0.95
  ki_y: 0.0
  kd_y: 0.0
  kp_z: 1.0
  ki_z: 0.0
  kd_z: 0.0
  kp_vx: 1.8
  ki_vx: 0.4
  kd_vx: 0.2
  kp_vy: 1.8
  ki_vy: 0.4
  kd_vy: 0.2
  kp_vz: 4.0
  ki_vz: 2.0
  kd_vz: 0.0
  kp_yaw: 0.56
  ki_yaw: 0.28
  kd_yaw: 0.2
  kp_pitch: 0.975
  ki_pitch: 1.3
  kd_pitch: 0.15
  kp_roll: 0.975
  ki_roll: 1.3
  kd_roll: 0.15
# Bounds hold the PX4-derived start and Table 9 (see configs/tuning/pid_position.yaml for
# the attitude scale).
bounds:
  kp_x: [0.2, 8.0]
  ki_x: [0.0, 1.0]
  kd_x: [0.0, 2.0]
  kp_y: [0.2, 8.0]
  ki_y: [0.0, 1.0]
  kd_y: [0.0, 2.0]
  kp_z: [0.2, 10.0]
  ki_z: [0.0, 1.0]
  kd_z: [0.0, 3.0]
  kp_vx: [0.5, 30.0]
  ki_vx: [0.0, 5.0]
  kd_vx: [0.0, 2.0]
  kp_vy: [0.5, 30.0]
  ki_vy: [0.0, 5.0]
  kd_vy: [0.0, 2.0]
  kp_vz: [0.5, 20.0]
  ki_vz: [0.0, 5.0]
  kd_vz: [0.0, 2.0]
  kp_yaw: [0.02, 3.0]
  ki_yaw: [0.0, 0.5]
  kd_yaw: [0.005, 1.0]
  kp_pitch: [0.02, 1.5]
  ki_pitch: [0.0, 2.0]
  kd_pitch: [0.002, 0.3]
  kp_roll: [0.02, 1.5]
  ki_roll: [0.0, 2.0]
  kd_roll: [0.002, 0.3]
