# Section 3.1.3 (Figures 16-18): the flower trajectory, z = 10 m up, tracking from 30 s.
name: flower
section: "3.1.3"
description: "take off at 0 s to 10 m; track the flower from 30 s for one 50 s period"
duration: 82.0
z: [{type: step, t0: 0.0, value: -10.0}]
flower: {t_start: 30.0, amplitude: 10.0, w1: 0.125, p1: 3.75, w2: 0.25, p2: 7.5}
metrics: tracking
hold_from: 30.0
