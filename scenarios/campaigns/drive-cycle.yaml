# The 10-minute synthetic drive cycle with every law of the controller (3 runs of 600 s simulated).
# Its whole-cycle scores are the cycle_* columns of the results (bench/cycle_score.py).
name: drive-cycle
matrix:
  scenarios: [../cycle-synthetic.yaml]
  laws: [all]
