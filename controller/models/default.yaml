# Control-oriented CA50 model (Sui, Hall & Kapadia Eqs. 1, 3, 4, 13), calibrated on the emulator.
# Schema: see controller/models/paper.yaml. Generated file: do not edit, regenerate with
#   python -m bench.calibration.fit /tmp/sweep-default --out controller/models/default.yaml --holdout 0.2 --seed 0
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
  1: {c1: -5.583589450e-04, c2: 1.555641426e+00, c3: -1.329032577e+01, c4: -2.549758241e-02, c5: -2.847405392e-02, c6: 6.900259825e-02, c7: 4.340549422e-02, c8: 3.655942880e-02, c9: -3.044808443e-02}
  2: {c1: -5.137941373e-04, c2: 1.517085340e+00, c3: 2.230472694e+00, c4: -2.367601636e-02, c5: -2.712566711e-02, c6: 6.718262130e-02, c7: 4.175299555e-02, c8: 3.548059041e-02, c9: -3.069447980e-02}
  3: {c1: -5.557290334e-04, c2: 1.556918902e+00, c3: -1.632616855e+01, c4: -2.607053310e-02, c5: -2.887967022e-02, c6: 6.957672936e-02, c7: 4.391575939e-02, c8: 3.698361172e-02, c9: -3.037274929e-02}
  4: {c1: -5.021184627e-04, c2: 1.507856307e+00, c3: 5.609795454e+00, c4: -2.332131670e-02, c5: -2.688579706e-02, c6: 6.682953708e-02, c7: 4.142826971e-02, c8: 3.480847486e-02, c9: -3.057280473e-02}
  5: {c1: -5.330039711e-04, c2: 1.533028586e+00, c3: -4.121040128e+00, c4: -2.439124200e-02, c5: -2.761971751e-02, c6: 6.789900437e-02, c7: 4.240507925e-02, c8: 3.569947059e-02, c9: -3.031124856e-02}
  6: {c1: -5.614384656e-04, c2: 1.558608280e+00, c3: -1.471287622e+01, c4: -2.568996914e-02, c5: -2.860825935e-02, c6: 6.918687017e-02, c7: 4.357636790e-02, c8: 3.514151522e-02, c9: -3.070051280e-02}
combustion:
  c10: 2.558959973e-04
  c11: 1.034125187e-03
  c12: -6.394936793e-02
  c13: 4.385518697e+03
  c14: -5.959284881e-01
  c16: 4.596471620e-01
  c17: 2.454687216e-01
  c18: 9.954757326e+00
  kc: 1.200000000e+00
