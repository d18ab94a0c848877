# Table 2: magnetic field settings (paper section 2).
north: 0.4487               # Gauss, N
east: 0.01669               # Gauss, E
down: 0.89353               # Gauss, D
inclination: 63.33588       # deg, Incl
declination: 2.13           # deg, Decl
horizontal_intensity: 0.44901  # oersted, H-Magn
total_intensity: 1.0        # Gauss, T-Magn
