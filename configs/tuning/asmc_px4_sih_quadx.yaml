# PSO search space for the adaptive SMC's adaptation through PX4's inner loop on sih_quadx (issue 18: the ASMC
# flown through PX4), with the objective and budget of the SMC's SIH set (configs/tuning/smc_px4_sih_quadx.yaml):
# the tuning and step flights, the normalized eq. (45) score, noise-free, 100 iterations x 30 particles, seed 0.
# Every particle flies as `px4-smc simulate --airframe sih_quadx --controller asmc` (the compiled PX4 loop,
# tests/test_fast_rollout.py).
#   px4-smc tune --controller asmc --space configs/tuning/asmc_px4_sih_quadx.yaml \
#       --out configs/gains/asmc_px4_sih_quadx.yaml
#   python scripts/tune_yaw_reference.py --controller asmc --airframe sih_quadx \
#       --gains configs/gains/asmc_px4_sih_quadx.yaml ... --out configs/gains/asmc_px4_sih_quadx.yaml
# As configs/tuning/asmc.yaml does with the tuned SMC: the surfaces and the gains of Table 7's structure are the
# SMC's PX4 set for this airframe (configs/gains/smc_px4_sih_quadx.yaml), fixed; c_x, c_y are the ceilings of
# the adapted reaching gains. Only the outer adaptation flies here: the attitude is PX4's loop, and the yaw
# reference (a4, k7, gamma_yaw) is tuned apart, as for the SMC.
controller: asmc
airframe: sih_quadx            # configs/px4_airframes/sih_quadx.yaml
outer_rate: 100.0       # Hz: the node's telemetry rate (px4-smc fly --rate, default 100)
flights:                # as smc_px4_sih_quadx.yaml
  - scenario: tuning    # section 2.4.2: 0 -> (4, 4, -20) m, yaw 0 -> 90 deg, all at t = 0
    duration: 30.0
  - scenario: step      # section 3.1.1: z at 5 s, x and y from hover at 15 s, yaw at 40 s (60 s)
score: normalized
fixed:
  epsilon: 0.5          # eq. (11); also the adaptation's boundary layer
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
  # the law's chattering design, as configs/tuning/asmc.yaml (not tuned; no extra x/y switching gain)
  gamma_xy: 0.0
  k_xy_max: 0.0
  c_floor: 0.2
  k_floor: 0.3
  # not flown here (PX4's attitude loop): configs/gains/asmc_tuned.yaml's
  gamma_att: 7.186302125351036
  gamma_yaw: 6.735595349022249
  # configs/gains/smc_px4_sih_quadx.yaml's
  a1: 1.4956608291743918
  a2: 6.930074579719254
  b1x: 3.1856443324125587
  b2x: 1.2374085161203896
  b1y: 3.9385677638497882
  b2y: 1.0322890824501052
  c_x: 3.0789953512140706
  c_y: 1.8496428476220546
  b3: 3.592167052849674
  b4: 3.572938410366
  a3: 9.502946823187566
  k5: 0.09684936270575639
  a4: 1.5
  k7: 0.25
bounds:                 # configs/tuning/asmc.yaml's
  gamma_z: [0.0, 20.0]
  k_z_max: [0.0, 5.0]
  gamma_c: [0.0, 20.0]  # 1/m^2: ch_dot = gamma_c s^2
  leak: [0.05, 5.0]     # 1/s, inside the layer
start:                  # particle 0: configs/gains/asmc_tuned.yaml
  gamma_z: 11.085262136340853
  k_z_max: 1.3726285390310238
  gamma_c: 3.9081725097496745
  leak: 2.1920748017479506
