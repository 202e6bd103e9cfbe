# Paper Table 8: a change in reference CA50 (8 -> 10 CAD aTDC at 10 s).
name: case2-ca50-step
duration_s: 20
seed: 0
setpoints:
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 2.0, phi: 0.7, egr: 0.25, ca50_ref: 8}
  - {t: 10, ca50_ref: 10}
