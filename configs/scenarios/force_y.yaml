# Section 3.2.1 (Figure 19): constant force disturbance of 1 m/s^2 in y, holding the origin at 10 m.
name: force_y
section: "3.2.1"
description: "hold (0, 0, 10 m up); 1 m/s^2 force disturbance in y from 20 s"
duration: 40.0
z: [{type: step, t0: 0.0, value: -10.0}]
disturbances:
  force: {terms: [{t0: 20.0, value: [0.0, 1.0, 0.0]}]}   # m/s^2, NED
metrics: hold
hold_from: 20.0
