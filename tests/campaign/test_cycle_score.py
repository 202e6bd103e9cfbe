"""Whole-run scores of a drive cycle: integral of |error| over time, share within +-1 CAD, worst excursion."""

from __future__ import annotations

import numpy as np
import pytest

from bench.buslog import FrameCounts
from bench.cycle_score import cycle_score
from bench.score import CylinderSeries, RunData


def _run(errors_by_cyl: dict[int, list[float]], dt_s: float = 0.1) -> RunData:
    empty = np.zeros(0)
    cylinders = {}
    for cyl, errors in errors_by_cyl.items():
        n = len(errors)
        cylinders[cyl] = CylinderSeries(
            time_s=np.arange(n) * dt_s,
            cycle=np.arange(n),
            ca50=8.0 + np.asarray(errors),
            fired=np.ones(n, bool),
            ca50_ref=np.full(n, 8.0),
            soi=np.zeros(n),
            phase=np.zeros(n, np.int64),
            soi_source=np.zeros(n, np.int64),
        )
    return RunData(
        cylinders, empty, empty, empty, empty, empty, np.zeros(0, np.int64), empty, {}, {}, {}, FrameCounts()
    )


def test_a_constant_half_cad_error_over_ten_seconds_integrates_to_five_cad_seconds():
    s = cycle_score(_run({1: [0.5] * 101}))["1"]
    assert s["iae_cad_s"] == pytest.approx(5.0) and s["mean_abs_err_cad"] == pytest.approx(0.5)


def test_the_share_within_one_cad_counts_cycles_on_the_band_edge_inside():
    s = cycle_score(_run({1: [0.0, 1.0, -1.0, 1.5]}))["1"]
    assert s["within_1cad"] == pytest.approx(0.75)


def test_the_worst_excursion_is_signed_and_timed_and_all_takes_the_worst_cylinder():
    scores = cycle_score(_run({1: [0.2, -2.5, 0.1], 2: [3.0, 0.0, 0.0]}))
    assert scores["1"]["worst_err_cad"] == pytest.approx(-2.5) and scores["1"]["worst_t_s"] == pytest.approx(
        0.1
    )
    assert scores["all"]["worst_err_cad"] == pytest.approx(3.0)
    assert scores["all"]["within_1cad"] == pytest.approx(4 / 6)
