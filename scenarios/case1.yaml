# Paper Table 7: a change in target boost pressure (1.5 -> 2.5 bar at 10 s).
name: case1-boost-step
duration_s: 20
seed: 0
setpoints:
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 1.5, phi: 0.7, egr: 0.25, ca50_ref: 8}
  - {t: 10, boost_bar: 2.5}
