# Table 4: initial position settings (paper section 2).
lat: 55.753395    # deg, LAT
lon: 37.625427    # deg, LON
alt: 155.0        # m, ALT (above mean sea level)
init_north: 0.0   # m, INIT-N
init_east: 0.0    # m, INIT-E
init_down: 0.0    # m, INIT-D
gravity: 9.81     # m/s^2, Grav
