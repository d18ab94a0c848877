# Table 7 (SMC parameters after PSO tuning) and the fixed parameters of section 2.4.2.
controller: smc
source: "paper, Table 7"
gains:
  a1: 3.5524     # 1/s, x/y sliding surface (eq. 7)
  a2: 10.0000    # 1/s, z sliding surface (eq. 15)
  k2: 3.5524     # 1/s, eq. (9); = a1 (eq. 12)
  b1x: 0.7426    # eq. (10)
  b2x: 1.4305
  b1y: 0.5930
  b2y: 1.0895
  c_x: 0.2871    # 1/s, eq. (9)
  c_y: 0.3867
  b3: 0.6373     # eq. (17)
  b4: 0.0223
  a3: 8.1910     # 1/s, roll/pitch surfaces (eq. 21, 26)
  k5: 0.0388     # eq. (22), (27)
  k6: 0.0219     # a3 = 2 sqrt(2) Tmax l k6 / Jx (eq. 23)
  a4: 2.7640     # 1/s, yaw surface (eq. 31)
  k7: 0.3147     # eq. (32)
  k8: 0.1244     # a4 = 4 Qmax k8 / Jz (eq. 33)
  k4: 0.5000     # a2 = 4 Tmax k4 / m (eq. 18)
  # fixed parameters, section 2.4.2
  epsilon: 0.5
  k1: 0.001
  k3: 0.1
  k_ob: 5.0
