# Table 8 (PSO-tuned parameters in the PID-position-only controller, Figure 2).
# The paper gives no units; they are read as (docs/paper-deviations.md, "PID baselines"):
#   x, y, z: error in m -> desired acceleration in m/s^2 (kp 1/s^2, ki 1/s^3, kd 1/s)
#   yaw, pitch, roll: error in rad -> virtual control tau_Y, tau_P, tau_R (kp 1/rad, ki 1/(rad s), kd s/rad)
controller: pid-position
source: "paper, Table 8"
gains:
  kp_x: 25.6353      # Table 8, x Kp
  ki_x: 0.1436       # Table 8, x Ki
  kd_x: 21.3759      # Table 8, x Kd
  kp_y: 27.1769      # Table 8, y Kp
  ki_y: 0.2372       # Table 8, y Ki
  kd_y: 20.2633      # Table 8, y Kd
  kp_z: 3.2393       # Table 8, z Kp
  ki_z: 0.2637       # Table 8, z Ki
  kd_z: 2.2944       # Table 8, z Kd
  kp_yaw: 0.3017     # Table 8, Yaw Kp
  ki_yaw: 0.0004     # Table 8, Yaw Ki
  kd_yaw: 0.1879     # Table 8, Yaw Kd
  kp_pitch: 0.0885   # Table 8, Pitch Kp
  ki_pitch: 0.0113   # Table 8, Pitch Ki
  kd_pitch: 0.0398   # Table 8, Pitch Kd
  kp_roll: 0.0885    # Table 8, Roll Kp
  ki_roll: 0.0113    # Table 8, Roll Ki
  kd_roll: 0.0398    # Table 8, Roll Kd
  tilt_max_deg: 50.0 # section 2.1: roll and pitch limited to 50 deg
