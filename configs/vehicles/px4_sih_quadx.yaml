# PX4 SIH quadrotor X (airframe 10040 sihsim_quadx), PX4 defaults of the SIH_* params.
# SIH: thrust of a rotor = SIH_T_MAX * u (linear), drag linear in v and w.
name: px4_sih_quadx
description: "PX4 SIH quadx defaults: SIH_MASS 1.0, SIH_T_MAX 5 N, SIH_Q_MAX 0.1 N m, MPC_THR_HOVER 0.5"
vehicle:
  mass: 1.0          # kg, SIH_MASS
  arm_length: 0.2    # m, SIH_L_ROLL
  Jx: 0.025          # kg m^2, SIH_IXX
  Jy: 0.025          # kg m^2, SIH_IYY
  Jz: 0.030          # kg m^2, SIH_IZZ
  K1: 0.0            # N/(m/s)^2; SIH drag is linear (SIH_KDV 1 N/(m/s)): left to the observers
  K2: 0.0            # N m/(rad/s)^2; SIH_KDW is linear too
  T_max: 5.0         # N per rotor, SIH_T_MAX
  Q_max: 0.1         # N m per rotor, SIH_Q_MAX
  pwm_max: 2000.0
  pwm_min: 1000.0
# total thrust = m g u / u_hover, u_hover = MPC_THR_HOVER as read from the running PX4
thrust_model: hover
hover_thrust: 0.5
hover_param: MPC_THR_HOVER
# EKF2's output velocity disagrees with its position for seconds after a manoeuvre (jMAVSim's GPS
# is 200 ms late where EKF2_GPS_DELAY says 110 ms; SIH's EKF2 corrections): the node blends the
# velocity towards the position's rate of change (NodeConfig.velocity_blend_s; docs/px4-sitl.md)
velocity_blend_s: 0.25
