# Section 3.1.2 (d): ramp only in yaw. The paper gives no slope: 5 deg/s for 18 s (90 deg),
# after a take-off to 10 m.
name: ramp_yaw
section: "3.1.2"
description: "take off to 10 m at 1 s; yaw ramps at 5 deg/s from 15 s to 33 s"
duration: 40.0
z: [{type: step, t0: 1.0, value: -10.0}]
yaw: [{type: ramp, t0: 15.0, slope: 5.0, t1: 33.0}]
metrics: tracking
hold_from: 15.0
