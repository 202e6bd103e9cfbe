# The runs-per-second figure: the first 8 draws of robustness-200.yaml (the same seed, so the same runs),
# each with every law: 8 x the controller's laws (32 runs with the four laws of this release; the name
# is from the three-law release). Run with --workers 1 and --workers 2 (README, Figures).
name: speed-24
draws:
  count: 8
  seed: 2026
  scenarios: [../case1.yaml, ../case2.yaml, ../case3.yaml, ../case4.yaml]
  laws: [all]
  engines: [maxxforce13, large-spread, worn-injectors]
  bias: {pim_bar: [-0.1, 0.1], tim_K: [-5, 5], egr: [-0.05, 0.05], phi: [-0.05, 0.05], xr: [-0.03, 0.03]}
  noise: {ca50_meas_std: [0.0, 0.5]}
