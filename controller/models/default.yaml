# Control-oriented CA50 model (Sui, Hall & Kapadia Eqs. 1, 3, 4, 13), calibrated on the emulator.
# Schema: see controller/models/paper.yaml. Generated file: do not edit, regenerate with
#   python -m bench.calibration.fit out/sweep-default --out controller/models/default.yaml --holdout 0.2 --seed 0
# sweep: 288 operating points x 6 cylinders, sweep seed 0, 12.0 s per point averaged over the last 2.0 s;
# fit on 230 points, 58 held out (split seed 0).
# Eq. 3 fitted to the true T_IVC, Eq. 4 to the true P_IVC (per cylinder), Eq. 13 (shared) by
# Levenberg-Marquardt to the measured CA50 and SOC (SOC residual weight 0.2), kc bounded to 1.2..1.4;
# EGR from Eq. 1 (ambient O2 mass fraction 0.2314), X_d = EGR + X_r with X_r = 0.0642.
# Units: pressure bar, EGR fraction (why: see the docstring of bench/calibration/fit.py).
description: "Calibrated on an emulator sweep (288 points) by bench.calibration.fit"
units:
  pressure: bar
  speed: rpm
  temperature: K
  egr: fraction
cylinders:
  1: {c1: 8.096201684e-04, c2: 2.762840232e-01, c3: 1.456238058e+02, c4: -2.998828699e-02, c5: 1.071379084e-02, c6: -2.261650031e-02, c7: 5.733924663e-02, c8: -9.871180362e-03, c9: 1.535872994e-02}
  2: {c1: 9.214704471e-04, c2: 2.265352507e-01, c3: 1.573671327e+02, c4: -2.473830805e-02, c5: 8.923497688e-03, c6: -6.552349043e-03, c7: 5.442314682e-02, c8: -9.426352447e-03, c9: 1.505044988e-02}
  3: {c1: 9.769451728e-04, c2: 1.707734609e-01, c3: 1.632615259e+02, c4: -2.717914925e-02, c5: 1.113263973e-02, c6: -1.624788797e-02, c7: 5.548805061e-02, c8: -9.219997879e-03, c9: 1.493604422e-02}
  4: {c1: 9.972202130e-04, c2: 1.797853310e-01, c3: 1.660169998e+02, c4: -2.674766054e-02, c5: 8.020533014e-03, c6: -5.711034938e-03, c7: 5.506252715e-02, c8: -9.670370574e-03, c9: 1.522347340e-02}
  5: {c1: 8.827825687e-04, c2: 2.362373844e-01, c3: 1.533353886e+02, c4: -2.960881182e-02, c5: 1.027036633e-02, c6: -1.148922525e-02, c7: 5.584959364e-02, c8: -9.762346992e-03, c9: 1.533839300e-02}
  6: {c1: 9.006252110e-04, c2: 2.461898415e-01, c3: 1.562029845e+02, c4: -2.616573874e-02, c5: 7.688033187e-03, c6: -1.193141585e-03, c7: 5.452438117e-02, c8: -9.507846239e-03, c9: 1.511951435e-02}
combustion:
  c10: 3.751259806e-03
  c11: 3.672438247e-04
  c12: 8.492451772e-02
  c13: 2.089543247e+05
  c14: -1.551069377e+00
  c16: -7.423883287e-01
  c17: 2.093679375e-01
  c18: 1.214792694e+01
  kc: 1.200000000e+00
