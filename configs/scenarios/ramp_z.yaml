# Section 3.1.2 (c): ramp only in z. The paper gives no slope: climb at 0.5 m/s for 40 s (20 m).
name: ramp_z
section: "3.1.2"
description: "z climbs at 0.5 m/s from 5 s to 45 s"
duration: 50.0
z: [{type: ramp, t0: 5.0, slope: -0.5, t1: 45.0}]
metrics: tracking
hold_from: 5.0
