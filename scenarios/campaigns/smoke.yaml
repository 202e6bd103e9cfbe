# A small campaign (about half a minute): the paper's Case 2 for 4 s with two laws and two pressure biases,
# and two seeded draws of engine, seed, bias and noise with every law.
name: smoke
duration_s: 4
matrix:
  scenarios: [../case2.yaml]
  laws: [adaptive, pid]
  bias: {pim_bar: [0.0, 0.1]}
draws:
  count: 2
  seed: 7
  scenarios: [../case1.yaml, ../case3.yaml]
  laws: [all]
  engines: [maxxforce13, large-spread, worn-injectors]
  bias: {pim_bar: [-0.1, 0.1], tim_K: [-5, 5]}
  noise: {ca50_meas_std: [0.0, 0.5]}
