# Section 2.4.2: the PSO tuning flight. Start at 0; targets x = 4 m, y = 4 m,
# 20 m up, yaw 90 deg, all from t = 0.
name: tuning
section: "2.4.2"
description: "x, y 0 -> 4 m, z 0 -> 20 m up, yaw 0 -> 90 deg, all at t = 0"
duration: 20.0
z: [{type: step, t0: 0.0, value: -20.0}]
x: [{type: step, t0: 0.0, value: 4.0}]
y: [{type: step, t0: 0.0, value: 4.0}]
yaw: [{type: step, t0: 0.0, value: 90.0}]
metrics: step
