# The paper's vehicle (Table 5). It is also jMAVSim's default quadrotor
# (mass 0.8 kg, arm 0.33/2 m, 4 N and 0.05 N m per rotor, J = 0.005/0.005/0.009).
# Flown against the bundled fake vehicle, which simulates exactly this model.
name: paper
description: "Table 5 quadrotor (paper section 2.1); the fake vehicle's default plant"
vehicle:
  mass: 0.8          # kg
  arm_length: 0.165  # m
  Jx: 0.005          # kg m^2
  Jy: 0.005          # kg m^2
  Jz: 0.009          # kg m^2
  K1: 0.01           # N/(m/s)^2
  K2: 0.0            # N m/(rad/s)^2
  T_max: 4.0         # N per rotor
  Q_max: 0.05        # N m per rotor
  pwm_max: 2000.0    # us
  pwm_min: 1000.0    # us
# eq. (5): total thrust = 4 T_max u, u = mean motor command = normalised thrust
thrust_model: paper
hover_thrust: 0.4905   # -, m g / (4 T_max) = 0.8 * 9.81 / 16
hover_param: ""        # the fake vehicle's plant is eq. (5): nothing to read
