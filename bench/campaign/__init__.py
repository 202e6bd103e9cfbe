"""``hil campaign``: many lockstep runs of the real nodes (a matrix and/or seeded draws over scenarios,
laws, engines, sensor bias and noise, faults and seeds) on a local process pool or a Dask cluster, their
scores in one columnar table, and a report of the distributions, the worst runs and robustness maps.

Modules: :mod:`.spec` (the campaign file and its runs), :mod:`.runner` (jobs and the campaign loop),
:mod:`.results` (the table, written as runs finish), :mod:`.report` (report.md and plots), :mod:`.cli`.
"""
