# PX4 SIH's sensors and what PX4's EKF2 assumes of them, for the fake vehicle flying the SIH airframe
# (configs/px4_airframes/sih_quadx.yaml names this file). PX4 main f2471861; files under
# PX4-Autopilot/src/modules/ unless said otherwise. Numbers only, nothing of PX4's code.
#
# sensors: what the simulated sensors read (px4_smc.params.SensorParams). Where PX4's noise differs
# per axis the scalar is 1 and the *_noise_axes factors are PX4's stds.
sensors:
  imu_rate: 250.0       # Hz: simulation/simulator_sih/sih.cpp lockstep_loop, min(IMU_GYRO_RATEMAX 800,
                        #     IMU_INTEG_RATE 250) of the SIH log's parameters (configs/px4_params/sih_quadx.json)
  accel_noise: 1.0      # m/s^2, times accel_noise_axes
  accel_noise_axes: [0.5, 1.7, 1.4]    # m/s^2 std, body x y z: sih.cpp reconstruct_sensors_signals,
                                       #   noiseGauss3f(0.5f, 1.7f, 1.4f) while thrust is non-zero (armed)
  gyro_noise: 1.0       # rad/s, times gyro_noise_axes
  gyro_noise_axes: [0.14, 0.07, 0.03]  # rad/s std: sih.cpp, noiseGauss3f(0.14f, 0.07f, 0.03f) armed
  mag_rate: 50.0        # Hz: simulation/sensor_mag_sim/SensorMagSim.cpp, ScheduleOnInterval(20_ms)
  mag_noise: 1.0        # Gauss, times mag_noise_axes
  mag_noise_axes: [0.02, 0.02, 0.03]   # Gauss std: SensorMagSim.cpp, noiseGauss3f(0.02f, 0.02f, 0.03f)
  baro_rate: 20.0       # Hz: simulation/sensor_baro_sim/SensorBaroSim.cpp, ScheduleOnInterval(50_ms)
  baro_noise: 0.087     # m: SensorBaroSim.cpp "1 Pa RMS noise" (no drift: _baro_drift_pa_per_sec 0),
                        #   1 Pa / (rho g) with the ISA density at SIH's home altitude (489 m, 1.17 kg/m^3)
  gps_interval: 0.125   # s: simulation/sensor_gps_sim/SensorGpsSim.cpp, ScheduleOnInterval(125_ms), 8 Hz
  gps_delay: 0.0        # s: SensorGpsSim.cpp stamps the fix with the ground truth's own timestamp_sample
  gps_start: 0.0        # s
  gps_pos_noise: 1.0    # m, times gps_pos_noise_axes
  gps_pos_noise_axes: [0.2, 0.135, 0.5]  # m std N E D: SensorGpsSim.cpp, generate_wgn() * 0.2 / R on the
                                       #   latitude and on the longitude (radians), * 0.5 m on the altitude; a radian of
                                       #   longitude is R cos(lat) metres, so east is 0.2 cos(SIH_LOC_LAT0 47.3977 deg)
                                       #   = 0.135 m (on SIH logs sensor_gps less the ground truth: 0.198 m N, 0.134 m E)
  gps_vel_noise: 1.0    # m/s, times gps_vel_noise_axes
  gps_vel_noise_axes: [0.06, 0.077, 0.158]  # m/s std N E D: SensorGpsSim.cpp, noiseGauss3f(0.06f, 0.077f, 0.158f)
  accel_bias: 0.0       # SIH draws no bias and no walk (sih.cpp)
  gyro_bias: 0.0
  gyro_bias_walk: 0.0
  accel_bias_walk: 0.0
# Not modelled: SIH's lower noise while disarmed (accel 0.1, gyro 0.01 with zero thrust), the Earth's
# spin in SIH's gyro (7.3e-5 rad/s).
#
# estimator: what the project's EKF assumes (px4_smc.estimation.params.EstimatorParams, the fields
# given here override EstimatorParams.from_sensors): PX4's EKF2 parameters as the SIH airframe
# (ROMFS/px4fmu_common/init.d-posix/airframes/10040_sihsim_quadx) runs them, read from the SIH log
# (configs/px4_params/sih_quadx.json), converted where the two filters differ in form.
estimator:
  # EKF2 fuses on a delayed horizon whatever the sensors' delays (EKF2_GPS_DELAY, _BARO_, _MAG_ are 0 here): the
  # oldest sample of an IMU buffer of ceil(EKF2_DELAY_MAX 200 ms / EKF2_PREDICT_US 10 ms) = 20 down-sampled
  # samples (ekf2/EKF/estimator_interface.cpp initialise_interface), 8 ms apart at SIH's 250 Hz: 19 x 8 ms.
  # The SIH logs' estimator_states read timestamp - timestamp_sample = 152 ms (median).
  horizon_delay: 0.152  # s
  # EKF2 adds (EKF2_ACC_NOISE dt)^2 per prediction at dt = EKF2_PREDICT_US 10 ms
  # (ekf2/EKF/covariance.cpp predictCovariance); this EKF adds (accel_noise dt)^2 per IMU sample at
  # 4 ms, so the same variance per second is accel_noise = EKF2_ACC_NOISE sqrt(10 / 4).
  accel_noise: 0.553    # m/s^2: EKF2_ACC_NOISE 0.35 x sqrt(2.5)
  gyro_noise: 0.0237    # rad/s: EKF2_GYR_NOISE 0.015 x sqrt(2.5)
  # EKF2 adds (dt EKF2_GYR_B_NOISE)^2 per 10 ms prediction: a walk of B sqrt(dt) per sqrt(s)
  gyro_bias_walk: 1.0e-4    # rad/s/sqrt(s): EKF2_GYR_B_NOISE 0.001 rad/s^2 x sqrt(0.01 s)
  accel_bias_walk: 3.0e-4   # m/s^2/sqrt(s): EKF2_ACC_B_NOISE 0.003 m/s^3 x sqrt(0.01 s)
  # GNSS: EKF2 takes max(the receiver's accuracy, its parameter) (ekf2/EKF/aid_sources/gnss/
  # gps_control.cpp); SensorGpsSim.cpp reports eph 0.9 m, epv 1.78 m, s_variance_m_s 0.4 m/s.
  gps_pos_noise: 0.9    # m: max(eph 0.9, EKF2_GPS_P_NOISE 0.5), north and east
  gps_hgt_noise: 1.78   # m: max(epv 1.78, 1.5 x EKF2_GPS_P_NOISE 0.5) (aid_sources/gnss/gnss_height_control.cpp;
                        #   the SIH logs' estimator_aid_src_gnss_hgt observation_variance 3.17 m^2 = 1.78^2)
  gps_vel_noise: 0.4    # m/s: max(s_variance_m_s 0.4, EKF2_GPS_V_NOISE 0.3)
  baro_noise: 3.5       # m: EKF2_BARO_NOISE
  mag_noise: 0.05       # Gauss: EKF2_MAG_NOISE
  # EKF2 reports its output predictor's state: a strapdown of the IMU pulled to the filter's velocity and
  # position by a PD+I (ekf2/EKF/output_predictor/output_predictor.cpp; px4_smc.estimation.chain.Ekf2Output)
  output_tau_pos: 0.25  # s: EKF2_TAU_POS
  output_tau_vel: 0.25  # s: EKF2_TAU_VEL
