# The structure the offboard node flies on PX4: the outer SMC at the telemetry rate over a link,
# PX4's attitude and rate loop with the SIH airframe's logged parameters, its allocation, rotor lag
# and drag (simulate --airframe sih_quadx), with a link round trip of 0-40 ms.
name: px4
description: >-
  The SMC as the offboard node flies it on PX4 SITL (SIH airframe), a link round trip of 0-40 ms,
  the plant mass +-15 % and a wind of 0-5 m/s; PX4 SITL's issue-13 targets.
samples: 300
seed: 3
scenarios: [step]
# cut before the yaw step at 40 s: in a wind the 90 deg yaw turn pushes x/y off the hold point, and the
# x/y settling time would be that turn's disturbance, not the x/y step's (24.5 s after the step at 15 s)
duration: 39.5
controllers: [smc]
estimator: ekf-like
airframe: sih_quadx
outer_rate: 100
parameters:
  link_delay: {uniform: [0.0, 0.04]}     # s, round trip
  mass: {uniform: [0.85, 1.15]}          # x the airframe's vehicle
  wind_speed: {uniform: [0.0, 5.0]}
  wind_direction: {uniform: [0.0, 360.0]}
# issue 13's targets, Ts in the 5 % band its SIH campaigns use (scripts/px4_sitl_campaign.py --band 0.05)
settling_band: 0.05
targets:
  x: {overshoot_pct: 4.5, settling_time_s: 3.0}
  y: {overshoot_pct: 4.5, settling_time_s: 3.0}
  z: {overshoot_pct: 3.0, settling_time_s: 4.0}
