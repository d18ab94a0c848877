# Section 3.2.3 (Figure 22): constant torque disturbance of 5 rad/s^2 about the pitch axis.
name: torque_pitch
section: "3.2.3"
description: "hold (0, 0, 10 m up); 5 rad/s^2 pitch torque disturbance from 20 s"
duration: 40.0
z: [{type: step, t0: 0.0, value: -10.0}]
disturbances:
  torque: {terms: [{t0: 20.0, value: [0.0, 5.0, 0.0]}]}   # rad/s^2, body FRD
metrics: hold
hold_from: 20.0
