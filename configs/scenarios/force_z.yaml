# Section 3.2.1 (Figure 19 e, f): constant force disturbance of 10 m/s^2 in z. Downward (+z, NED):
# an upward 10 m/s^2 would exceed g and no thrust could hold it; downward needs 15.8 N of the 16 N.
name: force_z
section: "3.2.1"
description: "hold (0, 0, 10 m up); 10 m/s^2 downward force disturbance from 20 s"
duration: 40.0
z: [{type: step, t0: 0.0, value: -10.0}]
disturbances:
  force: {terms: [{t0: 20.0, value: [0.0, 0.0, 10.0]}]}   # m/s^2, NED
metrics: hold
hold_from: 20.0
