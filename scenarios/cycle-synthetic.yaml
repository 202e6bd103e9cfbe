# A 10-minute synthetic transient drive cycle over the paper's Table 2 envelope (speed, boost, phi, EGR and
# the CA50 reference from the CSV, linearly interpolated; the charge temperature from the setpoint below).
# The cycle is ours and synthetic: tools/make_drive_cycle.py generated it (see the CSV's header).
name: cycle-synthetic-10min
duration_s: 600
seed: 0
drive_cycle: cycles/synthetic-transient-10min.csv
setpoints:
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 2.0, phi: 0.7, egr: 0.25, ca50_ref: 8}
