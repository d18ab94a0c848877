# Section 3.1.2 (a): ramp only in x. The paper gives no slope: 0.5 m/s for 20 s (10 m),
# after a take-off to 10 m.
name: ramp_x
section: "3.1.2"
description: "take off to 10 m at 1 s; x ramps at 0.5 m/s from 15 s to 35 s"
duration: 45.0
z: [{type: step, t0: 1.0, value: -10.0}]
x: [{type: ramp, t0: 15.0, slope: 0.5, t1: 35.0}]
metrics: tracking
hold_from: 15.0
