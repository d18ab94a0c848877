# Section 3.2.2 (Figures 20-21): from 18 s, +3 m/s of wind in N and in E every 5 s, each
# ramped at 4.2426 m/s^2 resultant (3 m/s per axis in 1 s); from 55 s back down to 0.
# The paper does not say how many steps: seven (18..48 s) reach 21 m/s per axis,
# 29.7 m/s resultant, just under the 30.5 m/s it reports as the maximum. The fall from
# 55 s is taken at the same rate, 3 m/s^2 per axis (7 s).
name: crosswind
section: "3.2.2"
description: "hold (0, 0, 10 m up) under a north-east wind rising 3 m/s per axis every 5 s from 18 s"
duration: 70.0
z: [{type: step, t0: 0.0, value: -10.0}]
wind:
  terms:
    - {t0: 18.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 23.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 28.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 33.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 38.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 43.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 48.0, value: [3.0, 3.0, 0.0], rise: 1.0}
    - {t0: 55.0, value: [-21.0, -21.0, 0.0], rise: 7.0}
metrics: hold
hold_from: 15.0
