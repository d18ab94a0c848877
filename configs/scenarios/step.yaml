# Section 3.1.1 (Figure 14, Table 10): step profile tracking.
name: step
section: "3.1.1"
description: "rise 0 -> 20 m at 5 s; x and y 0 -> 4 m at 15 s; yaw 0 -> 90 deg at 40 s"
duration: 60.0          # s
z: [{type: step, t0: 5.0, value: -20.0}]    # m, NED: 20 m up
x: [{type: step, t0: 15.0, value: 4.0}]     # m
y: [{type: step, t0: 15.0, value: 4.0}]     # m
yaw: [{type: step, t0: 40.0, value: 90.0}]  # deg
metrics: step
