# Section 3's scenarios, each over 50 seeds of the noise, the vehicle as Table 5: the paper's single
# flights as distributions.
name: paper
description: >-
  Every scenario of section 3 (steps, ramps, flower, crosswind, force and torque disturbances) on
  the Table 5 vehicle, 50 noise seeds each, for the four controllers.
samples: 50
seed: 2
scenarios: [step, ramp_x, ramp_y, ramp_z, ramp_yaw, flower, crosswind, force_x, force_y, force_z,
            torque_roll, torque_pitch, torque_yaw]
controllers: [smc, asmc, pid-position, pid-rate]
estimator: ekf-like
targets:
  x: {overshoot_pct: 4.5, settling_time_s: 2.4}
  y: {overshoot_pct: 4.5, settling_time_s: 2.4}
  z: {overshoot_pct: 3.1, settling_time_s: 3.311}
