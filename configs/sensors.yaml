# Table 1: sensor configuration (paper section 2), converted to SI.
gps_interval: 0.050   # s   (GPS_I = 50 ms)
gps_delay: 0.300      # s   (GPS_D = 300 ms)
gps_start: 0.010      # s   (GPS_S = 10 ms)
accel_noise: 0.05     # m/s^2, white-noise std per axis (ACC_N)
gyro_noise: 0.01      # rad/s, white-noise std per axis (GYO_N)
mag_noise: 0.005      # Gauss, white-noise std per axis (MAG_N)
baro_noise: 0.1       # m, pressure-altitude noise std (PRS_N)
# Beyond Table 1 (jMAVSim defaults where it has one; the paper gives none):
gps_pos_noise: 0.0    # m
gps_vel_noise: 0.0    # m/s
imu_rate: 250.0       # Hz, IMU and magnetometer, as jMAVSim
baro_rate: 50.0       # Hz
accel_bias: 0.0       # m/s^2, std of a constant bias drawn at start
gyro_bias: 0.0        # rad/s, std of a constant bias drawn at start
gyro_bias_walk: 0.0   # rad/s/sqrt(s)
accel_bias_walk: 0.0  # m/s^2/sqrt(s)
