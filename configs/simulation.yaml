# How the in-process simulation runs (not a paper table).
physics_rate: 1000.0   # Hz, RK4 step of eq. (1)
control_rate: 250.0    # Hz, controller update (PX4 runs its attitude loop at the IMU rate)
estimator: truth       # truth: the paper's Simulink stage; ekf: the PX4 stage (noisy sensors + estimator)
seed: 0                # noise seed
noise: true            # sensor noise on (only matters with estimator: ekf)
