"""Calibration of the controller's model: the sweep through the emulator, the sweep table, the fit.

- :mod:`.design`: the space-filling operating points over the paper's Table 2 ranges.
- :mod:`.sweep`: runs each point on the emulator node and averages its decoded frames.
- :mod:`.table`: the ``sweep.csv`` row schema, its writer and reader, the fit's array view.
- :mod:`.solver`: generic Levenberg-Marquardt, bounded parameters, scaled least squares.
- :mod:`.fit`: Eqs. (3), (4), (13) fitted to a sweep, validated on held-out points.
- :mod:`.plots`: parity plots (paper Figs. 4-5).
- :mod:`.sensitivity`: the paper's Table 11 (sensor errors through the calibrated model).
- :mod:`.cli`: ``hil sweep`` / ``python -m bench.calibration.sweep`` and ``python -m bench.calibration.fit``.
"""
