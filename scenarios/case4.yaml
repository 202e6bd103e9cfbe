# Paper Table 10: speed 1200 -> 1500 rpm and phi 0.5 -> 0.9 ramped over 0.5 s, EGR target 0 -> 50 % as a step,
# all at 10 s (the EGR fraction itself follows in about 0.7-0.9 s through the air-path loops).
name: case4-speed-phi-egr
duration_s: 20
seed: 0
setpoints:
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 2.0, phi: 0.5, egr: 0.0, ca50_ref: 8}
  - {t: 10, ramp_s: {speed_rpm: 0.5, phi: 0.5}, speed_rpm: 1500, phi: 0.9, egr: 0.5}
