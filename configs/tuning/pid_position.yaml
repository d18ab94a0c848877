# PSO search space for the PID-position-only baseline (Figure 2, Table 8), section 2.4.
# PID has no stability conditions: a particle that diverges or never settles scores 0.
# Units as docs/paper-deviations.md, "PID baselines": x, y, z output m/s^2
# (kp 1/s^2, ki 1/s^3, kd 1/s); roll, pitch, yaw act on rad and output the virtual
# controls tau_R, tau_P (+-0.05), tau_Y (+-0.1) (kp 1/rad, ki 1/(rad s), kd s/rad).
controller: pid-position
flights:                # as configs/tuning/smc.yaml: the same objective for every controller
  - scenario: tuning    # section 2.4.2, every axis steps at t = 0
    duration: 30.0
  - scenario: step      # section 3.1.1, the steps one after the other from hover
score: normalized
fixed:
  tilt_max_deg: 50.0    # section 2.1
# Section 2.4.1: "we judiciously select the initial PID gains in view of PX4 documentation".
# Particle 0 starts at PX4's multicopter defaults (v1.14 parameter reference) folded into
# this one-PID-per-axis structure: position P x velocity P (MPC_XY_P 0.95 x MPC_XY_VEL_P_ACC
# 1.8 = 1.71; MPC_Z_P 1.0 x MPC_Z_VEL_P_ACC 4.0 = 4.0), velocity P as kd, velocity I x
# position P as ki; attitude: angle P x rate P as kp, rate P as kd, rate I x angle P as ki
# (MC_PITCH_P 6.5, MC_PITCHRATE_P 0.15, I 0.2; MC_YAW_P 2.8, MC_YAWRATE_P 0.2, I 0.1). PX4's
# normalised torque setpoint is a per-motor command difference, as tau_P, tau_R, tau_Y of
# eq. (4)-(5) are, so it is taken 1:1 (the section 2.1 clips +-0.05 / +-0.1 then apply).
start:
  kp_x: 1.71
  ki_x: 0.38
  kd_x: 1.8
  kp_y: 1.71
  ki_y: 0.38
  kd_y: 1.8
  kp_z: 4.0
  ki_z: 2.0
  kd_z: 4.0
  kp_yaw: 0.56
  ki_yaw: 0.28
  kd_yaw: 0.2
  kp_pitch: 0.975
  ki_pitch: 1.3
  kd_pitch: 0.15
  kp_roll: 0.975
  ki_roll: 1.3
  kd_roll: 0.15
# Bounds hold both the PX4-derived start and Table 8 (except where Table 8 is outside what
# this vehicle's attitude loop can follow, see paper-deviations). Physical scale: the pitch
# loop is q-dot = 2 sqrt2 l Tmax tau_P / Jy = 373 tau_P (rad/s^2), so kp_pitch 1.5 is an
# attitude bandwidth near 24 rad/s, about a tenth of the 250 Hz control rate; yaw:
# r-dot = 4 Qmax tau_Y / Jz = 22 tau_Y.
bounds:
  kp_x: [0.2, 30.0]
  ki_x: [0.0, 3.0]
  kd_x: [0.2, 25.0]
  kp_y: [0.2, 30.0]
  ki_y: [0.0, 3.0]
  kd_y: [0.2, 25.0]
  kp_z: [0.5, 30.0]
  ki_z: [0.0, 5.0]
  kd_z: [0.5, 20.0]
  kp_yaw: [0.02, 3.0]
  ki_yaw: [0.0, 0.5]
  kd_yaw: [0.005, 1.0]
  kp_pitch: [0.02, 1.5]
  ki_pitch: [0.0, 2.0]
  kd_pitch: [0.002, 0.3]
  kp_roll: [0.02, 1.5]
  ki_roll: [0.0, 2.0]
  kd_roll: [0.002, 0.3]
