# Table 3: initial wind settings (paper section 2). All zero: wind is added by
# the scenarios (configs/scenarios/crosswind.yaml).
north: 0.0       # m/s, N-SET
east: 0.0        # m/s, E-SET
down: 0.0        # m/s, D-SET
north_dev: 0.0   # m/s, N-DEV (std of a first-order Gauss-Markov gust)
east_dev: 0.0    # m/s, E-DEV
down_dev: 0.0    # m/s, D-DEV
gust_time_constant: 1.0  # s, not in Table 3
