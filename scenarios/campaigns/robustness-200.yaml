# The issue's 200-run campaign: the paper's four cases, every law of the controller, the three shipped
# engines, drawn plant seeds and sensor biases of the size of the paper's Table 11 (+-5 K T_im, +-0.1 bar
# P_im, +-5 % EGR, +-0.05 phi, +-0.03 x_r) and CA50 measurement noise up to Table 12's 0.5 CAD.
# 67 draws, each run with every law (paired): 201 runs with three laws, 268 with four.
name: robustness-200
draws:
  count: 67
  seed: 2026
  scenarios: [../case1.yaml, ../case2.yaml, ../case3.yaml, ../case4.yaml]
  laws: [all]
  engines: [maxxforce13, large-spread, worn-injectors]
  bias: {pim_bar: [-0.1, 0.1], tim_K: [-5, 5], egr: [-0.05, 0.05], phi: [-0.05, 0.05], xr: [-0.03, 0.03]}
  noise: {ca50_meas_std: [0.0, 0.5]}
