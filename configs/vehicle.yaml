# Table 5: UAV dynamics model parameters (paper section 2.1).
mass: 0.8          # kg, m
arm_length: 0.165  # m, l: centre of the vehicle to centre of a propeller
Jx: 0.005          # kg m^2
Jy: 0.005          # kg m^2
Jz: 0.009          # kg m^2
K1: 0.01           # N/(m/s)^2 (Table 5 prints N/(m/s); eq. (2) is quadratic: F = -K1 v|v|)
K2: 0.0            # N m/(rad/s)^2 (Table 5 prints N m/(rad/s); eq. (2): M = -K2 w|w|)
T_max: 4.0         # N, full thrust of one motor
Q_max: 0.05        # N m, anti-torque of one motor at full thrust
pwm_max: 2000.0    # us, P_max
pwm_min: 1000.0    # us, P_min
