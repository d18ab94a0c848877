# Table 9 (PSO-tuned parameters in the PID-rate controller, Figure 3).
# The paper gives no units; they are read as (docs/paper-deviations.md, "PID baselines"):
#   x, y, z: error in m -> velocity setpoint in m/s (kp 1/s, ki 1/s^2, kd -)
#   vx, vy, vz: error in m/s -> desired acceleration in m/s^2 (kp 1/s, ki 1/s^2, kd -)
#   yaw, pitch, roll: error in rad -> virtual control tau_Y, tau_P, tau_R (kp 1/rad, ki 1/(rad s), kd s/rad)
controller: pid-rate
source: "paper, Table 9"
gains:
  kp_x: 1.5551       # Table 9, x Kp
  ki_x: 0.0          # Table 9, x Ki
  kd_x: 0.2287       # Table 9, x Kd
  kp_y: 1.7964       # Table 9, y Kp
  ki_y: 0.0          # Table 9, y Ki
  kd_y: 0.9217       # Table 9, y Kd
  kp_z: 5.5146       # Table 9, z Kp
  ki_z: 0.0617       # Table 9, z Ki
  kd_z: 1.8326       # Table 9, z Kd
  kp_vx: 28.5256     # Table 9, vx Kp
  ki_vx: 0.0         # Table 9, vx Ki
  kd_vx: 0.1133      # Table 9, vx Kd
  kp_vy: 27.4139     # Table 9, vy Kp
  ki_vy: 0.0         # Table 9, vy Ki
  kd_vy: 0.1745      # Table 9, vy Kd
  kp_vz: 5.5394      # Table 9, vz Kp
  ki_vz: 0.2710      # Table 9, vz Ki
  kd_vz: 0.3772      # Table 9, vz Kd
  kp_yaw: 0.2478     # Table 9, Yaw Kp
  ki_yaw: 0.0025     # Table 9, Yaw Ki
  kd_yaw: 0.1689     # Table 9, Yaw Kd
  kp_pitch: 0.0922   # Table 9, Pitch Kp
  ki_pitch: 0.0141   # Table 9, Pitch Ki
  kd_pitch: 0.0476   # Table 9, Pitch Kd
  kp_roll: 0.0922    # Table 9, Roll Kp
  ki_roll: 0.0141    # Table 9, Roll Ki
  kd_roll: 0.0476    # Table 9, Roll Kd
  tilt_max_deg: 50.0 # section 2.1: roll and pitch limited to 50 deg
  vel_max_xy: 20.0   # section 2.1: 20 m/s in XY
  vel_max_z: 10.0    # section 2.1: 10 m/s in Z
  vel_d_cutoff_hz: 5.0  # not in the paper: low-pass of the differenced velocity (PX4 MPC_VELD_LP default)
