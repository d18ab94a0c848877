# PX4 airframe jmavsim_iris: written by scripts/px4_airframe_from_ulog.py, do not edit by hand.
#   python scripts/px4_airframe_from_ulog.py sysid_jmavsim_px4.ulg --vehicle jmavsim_iris --motor-tau 0.005 --command-delay 0.008 --out configs/px4_airframes/jmavsim_iris.yaml
# px4: PX4's parameters as logged; vehicle: the simulator's model in the plant's terms
# (arm_length = rotor moment arm * sqrt(2), quad X); motor: rotor lag (s), command delay (s)
# and linear drag;
# identified: measured on the log, for the record.
name: jmavsim_iris
description: jMAVSim iris (airframe 10017), PX4 main f2471861; jMAVSim's built-in
  quadrotor
source:
  log: sysid_jmavsim_px4.ulg
  px4_git: f2471861a38cc43bdd23e9642fffb86fddcf4c87
  airframe: 10017
  vehicle_from: profile configs/vehicles/jmavsim_iris.yaml, rotor time constant 0.005
    s (--motor-tau)
px4:
  SYS_AUTOSTART: 10017
  MC_ROLL_P: 6.5
  MC_PITCH_P: 6.5
  MC_YAW_P: 2.8
  MC_YAW_WEIGHT: 0.4
  MC_ROLLRATE_MAX: 220.0
  MC_PITCHRATE_MAX: 220.0
  MC_YAWRATE_MAX: 200.0
  MC_ROLLRATE_P: 0.15
  MC_ROLLRATE_I: 0.2
  MC_ROLLRATE_D: 0.003
  MC_ROLLRATE_FF: 0.0
  MC_ROLLRATE_K: 1.0
  MC_PITCHRATE_P: 0.15
  MC_PITCHRATE_I: 0.2
  MC_PITCHRATE_D: 0.003
  MC_PITCHRATE_FF: 0.0
  MC_PITCHRATE_K: 1.0
  MC_YAWRATE_P: 0.2
  MC_YAWRATE_I: 0.1
  MC_YAWRATE_D: 0.0
  MC_YAWRATE_FF: 0.0
  MC_YAWRATE_K: 1.0
  MC_RR_INT_LIM: 0.3
  MC_PR_INT_LIM: 0.3
  MC_YR_INT_LIM: 0.3
  MC_YAW_TQ_CUTOFF: 2.0
  MC_AIRMODE: 0
  MPC_THR_HOVER: 0.5
  MPC_THR_MIN: 0.12
  MPC_THR_MAX: 1.0
  MPC_TILTMAX_AIR: 45.0
  MPC_MAN_Y_MAX: 150.0
  THR_MDL_FAC: 0.0
  IMU_GYRO_CUTOFF: 40.0
  IMU_DGYRO_CUTOFF: 30.0
  IMU_GYRO_RATEMAX: 800
  IMU_INTEG_RATE: 250
  EKF2_PREDICT_US: 10000
  CA_AIRFRAME: 0
  CA_METHOD: 2
  CA_ROTOR_COUNT: 4
  CA_ROTOR0_PX: 0.1515
  CA_ROTOR0_PY: 0.245
  CA_ROTOR0_PZ: 0.0
  CA_ROTOR0_AX: 0.0
  CA_ROTOR0_AY: 0.0
  CA_ROTOR0_AZ: -1.0
  CA_ROTOR0_CT: 6.5
  CA_ROTOR0_KM: 0.05
  CA_R0_SLEW: 0.0
  CA_ROTOR1_PX: -0.1515
  CA_ROTOR1_PY: -0.1875
  CA_ROTOR1_PZ: 0.0
  CA_ROTOR1_AX: 0.0
  CA_ROTOR1_AY: 0.0
  CA_ROTOR1_AZ: -1.0
  CA_ROTOR1_CT: 6.5
  CA_ROTOR1_KM: 0.05
  CA_R1_SLEW: 0.0
  CA_ROTOR2_PX: 0.1515
  CA_ROTOR2_PY: -0.245
  CA_ROTOR2_PZ: 0.0
  CA_ROTOR2_AX: 0.0
  CA_ROTOR2_AY: 0.0
  CA_ROTOR2_AZ: -1.0
  CA_ROTOR2_CT: 6.5
  CA_ROTOR2_KM: -0.05
  CA_R2_SLEW: 0.0
  CA_ROTOR3_PX: -0.1515
  CA_ROTOR3_PY: 0.1875
  CA_ROTOR3_PZ: 0.0
  CA_ROTOR3_AX: 0.0
  CA_ROTOR3_AY: 0.0
  CA_ROTOR3_AZ: -1.0
  CA_ROTOR3_CT: 6.5
  CA_ROTOR3_KM: -0.05
  CA_R3_SLEW: 0.0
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
motor:
  time_constant: 0.005
  linear_drag: 0.0
  linear_rot_drag: 0.0
  command_delay: 0.008
identified:
  allocation_check:
    samples: 593
    max_abs_error: 0.0
  yaw_torque_lowpass:
    best_cutoff_hz: 2.0
    r2: 0.9961
    gain: 0.983
    r2_unfiltered: 0.8233
  rate_response_after_logged_step_s:
    min: -0.028
    max: -0.008
    steps: 12
