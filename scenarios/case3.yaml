# Paper Table 9: speed 1200 -> 1500 rpm and equivalence ratio 0.5 -> 0.9, both ramped over 0.5 s at 10 s.
name: case3-speed-phi
duration_s: 20
seed: 0
setpoints:
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 2.0, phi: 0.5, egr: 0.25, ca50_ref: 8}
  - {t: 10, ramp_s: 0.5, speed_rpm: 1500, phi: 0.9}
