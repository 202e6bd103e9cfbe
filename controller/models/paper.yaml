# Control-oriented CA50 model coefficients: Sui, Hall & Kapadia, Tables 3-5, copied verbatim.
#
# THESE ARE THE MODEL'S STRUCTURE AND STARTING VALUES, NOT A FIT TO THIS ENGINE (or to the emulator).
# The paper does not state the units of its constants; the units below are inferred (see
# shared/reference/cylinder-model.md): with P in bar, N in rpm, T in K and EGR in percent the
# ignition-delay term of Eq. (13) is plausible (1.5-4.5 CAD at realistic P_SOI/T_SOI), but the T_IVC
# coefficients of Table 3 give implausible temperatures (~50 K at T_im = 300 K, 1200 rpm) and c18 makes
# the burn term only ~0.05-0.4 CAD. A calibration step writes controller/models/default.yaml with the
# same schema; load_model(None) prefers default.yaml over this file.
#
# Schema (every key below is required unless marked optional; unknown keys are errors):
#   description: str                     optional, free text (provenance)
#   units:                               units the coefficients assume; load_model converts
#     pressure: bar | kPa | Pa           P_im, P_IVC, P_SOI in Eqs. (3), (4), (15)
#     speed: rpm                         N in Eqs. (3), (4), (17)
#     temperature: K                     T_im, T_IVC, T_SOI
#     egr: percent | fraction            EGR in Eqs. (3), (15); X_d = EGR + X_r of Eqs. (16), (35)
#                                        is always formed as a mass fraction
#   cylinders:                           integer keys 1..6, all present
#     <n>: {c1..c7: Eq. (3) T_IVC, c8, c9: Eq. (4) P_IVC}
#   combustion:                          shared by all cylinders
#     c10, c11, c12, c13, c14: Eq. (15)/(17) ignition delay; c16, c18: Eq. (16) burn term;
#     c17: Eq. (18); kc: polytropic exponent IVC -> SOI (Eq. (35)), > 1 and <= 1.7
#   All coefficients are finite numbers.
description: "Paper Tables 3-5 verbatim (structure and starting values, not a fit to this engine)"
units:
  pressure: bar
  speed: rpm
  temperature: K
  egr: percent
cylinders:
  1: {c1: -7.35e-4, c2: 0.842, c3: -12.1, c4: 0.111, c5: -0.167, c6: 0.0204, c7: 0.0600, c8: -0.0580, c9: 0.0810}
  2: {c1: -7.68e-4, c2: 0.855, c3: -10.2, c4: 0.109, c5: -0.165, c6: 0.0195, c7: 0.0602, c8: -0.0504, c9: 0.0713}
  3: {c1: -8.00e-4, c2: 0.850, c3: -11.2, c4: 0.114, c5: -0.161, c6: 0.0177, c7: 0.0585, c8: -0.0462, c9: 0.0651}
  4: {c1: -8.24e-4, c2: 0.852, c3: -5.21, c4: 0.112, c5: -0.168, c6: 0.0171, c7: 0.0594, c8: -0.0488, c9: 0.0710}
  5: {c1: -8.53e-4, c2: 0.844, c3: -4.29, c4: 0.116, c5: -0.165, c6: 0.0152, c7: 0.0598, c8: -0.0386, c9: 0.0569}
  6: {c1: -8.73e-4, c2: 0.839, c3: 4.69, c4: 0.112, c5: -0.166, c6: 0.0136, c7: 0.0594, c8: -0.0388, c9: 0.0582}
combustion:
  c10: 1.11e-5
  c11: 8.03e-4
  c12: 7.56e-2
  c13: 8.22e+4
  c14: -1.15
  c16: 4.59
  c17: 0.628
  c18: 0.0251
  kc: 1.25
