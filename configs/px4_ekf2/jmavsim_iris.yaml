# PX4 EKF2's error on jMAVSim (its GPS 200 ms late, EKF2_GPS_DELAY 110 ms) as the fake vehicle emulates it
# for the jmavsim_iris airframe (sitl.estimation.Ekf2Error): responses to the vehicle's TRUE velocity,
# fitted by px4_smc.logs.estimate_error.fit_truth_driven_error on the five jMAVSim SITL flights of the
# campaign of record (2026-12-22 04:33-04:47 UTC, PX4 f2471861, px4.ulg's vehicle_local_position against
# vehicle_local_position_groundtruth, x and y, 11 s from each dash; docs/px4-sitl.md):
#   python scripts/px4_estimate_error.py LOGS... --truth-driven
# position: 0.110 m RMS raw, 0.024 m with the model; velocity: 0.083 m/s RMS raw, 0.033 m/s with it.
# The node's correction (configs/vehicles/jmavsim_iris.yaml ekf_position_error) is a different model, on
# EKF2's velocity: on the fake it now leaves the residual it leaves on PX4.
position:
  gain_s: 0.1258      # s x L(v_true; 3.0 rad/s, 0.8)
  wn_rad_s: 3.0
  zeta: 0.8
  slow_gain_s: -0.0434
  slow_wn_rad_s: 0.5
  slow_zeta: 0.6
  # the climb: the vertical term of the node's model (fitted on EKF2's vz; not refitted on the truth)
  down_gain_s: 0.105
  down_wn_rad_s: 2.0
  down_zeta: 1.0
velocity:
  gain_s: 0.1635      # s x d/dt L(v_true; 1.0 rad/s, 0.8): true less EKF2's velocity
  wn_rad_s: 1.0
  zeta: 0.8
