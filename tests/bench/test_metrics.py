"""Score v2 from its definitions (bench/metrics.py): synthetic CA50 error series with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from bench.metrics import (
    TIGHT_BANDS_CAD,
    iae,
    overshoot_of,
    peak_abs_error,
    phase_metrics,
    settle_index,
    settle_key,
    steady_state,
    summarise,
)

CYCLE_1200_RPM_S = 0.1  # four-stroke: 2 revolutions per cycle
CYCLE_1500_RPM_S = 0.08


def _decay(e0: float, ratio: float, n: int) -> np.ndarray:
    """e_k = e0 ratio^k (CAD): a first-order convergence."""
    return e0 * ratio ** np.arange(n)


def _times(n: int, period_s: float) -> np.ndarray:
    return np.arange(n) * period_s


@pytest.mark.parametrize(("band_cad", "cycles"), [(1.0, 3), (0.5, 4), (0.1, 7)])
def test_a_halving_error_from_8_cad_enters_and_stays_in_each_band_at_its_known_cycle(
    band_cad: float, cycles: int
) -> None:
    """8, 4, 2, 1, 0.5, 0.25, 0.125, 0.0625 ...: |e| <= 1 from k=3, <= 0.5 from k=4, <= 0.1 from k=7."""
    assert settle_index(_decay(8.0, 0.5, 30), band_cad) == cycles


def test_a_cycle_back_outside_the_band_restarts_the_settle_count() -> None:
    err = np.array([2.0, 0.05, 0.05, 0.3, 0.05, 0.05, 0.05])
    assert settle_index(err, 1.0) == 1
    assert settle_index(err, 0.5) == 1
    assert settle_index(err, 0.1) == 4  # the 0.3 CAD excursion at k=3


def test_an_error_inside_every_band_from_the_start_settles_in_0_cycles() -> None:
    assert [settle_index(np.full(20, 0.05), b) for b in (1.0, 0.5, 0.1)] == [0, 0, 0]


def test_an_error_exactly_on_a_band_edge_is_inside_it() -> None:
    assert settle_index(np.array([2.0, 1.0, -1.0]), 1.0) == 1
    assert settle_index(np.array([2.0, 8.1 - 8.0, -0.1]), 0.1) == 1  # 0.1000000000000005 from 8.1 - 8.0


def test_a_series_hovering_at_1p01_cad_never_settles_at_1_cad_but_iae_and_mean_show_how_near() -> None:
    err = np.full(100, -1.01)
    times = _times(100, CYCLE_1200_RPM_S)
    row = phase_metrics(err, times, times[-1])
    assert row["settle_cycles"] is None
    assert row[settle_key(0.5)] is None and row[settle_key(0.1)] is None
    assert row["iae"] == pytest.approx(101.0)
    assert row["peak_err"] == pytest.approx(1.01)
    assert row["err_mean"] == pytest.approx(-1.01) and row["err_std"] == pytest.approx(0.0, abs=1e-12)
    assert row["overshoot"] == 0.0  # never inside the band


def test_a_series_hovering_across_the_1_cad_edge_settles_only_after_its_last_excursion() -> None:
    err = np.array([1.01, 0.99] * 10 + [0.99] * 5)  # last 1.01 at k=18
    assert settle_index(err, 1.0) == 19
    assert settle_index(err, 0.5) is None


def test_a_series_that_ends_outside_the_band_never_settles() -> None:
    err = np.concatenate([np.full(30, 0.05), [1.5]])
    row = phase_metrics(err, _times(31, CYCLE_1200_RPM_S), 3.0)
    assert row["settle_cycles"] is None and row[settle_key(0.5)] is None and row[settle_key(0.1)] is None


def test_zero_mean_noise_of_0p05_cad_settles_in_every_band_and_its_std_is_the_noise_level() -> None:
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.05, 4000).clip(-0.09, 0.09)
    err = np.concatenate([[3.0, 1.2, 0.4], noise])
    times = _times(err.size, CYCLE_1200_RPM_S)
    row = phase_metrics(err, times, times[-1])
    assert (row["settle_cycles"], row[settle_key(0.5)], row[settle_key(0.1)]) == (2, 2, 3)
    assert row["err_std"] == pytest.approx(np.std(noise[-21:]), rel=1e-12)
    assert abs(row["err_mean"]) < 0.05


def test_noise_of_0p5_cad_settles_only_after_its_last_sample_beyond_the_band() -> None:
    err = np.random.default_rng(1).normal(0.0, 0.5, 200)
    err[-1] = 0.05  # the last cycle inside 0.1 CAD: settles after the last one outside
    outside = np.flatnonzero(np.abs(err) > 0.1)
    assert settle_index(err, 0.1) == outside[-1] + 1 and outside[-1] > 150
    err[-1] = 0.2
    assert settle_index(err, 0.1) is None


def test_iae_is_the_sum_of_the_absolute_errors_in_cad_cycles() -> None:
    assert iae(np.array([2.0, -1.0, 0.5, -0.25])) == pytest.approx(3.75)
    assert iae(_decay(8.0, 0.5, 60)) == pytest.approx(16.0)  # geometric series 8 / (1 - 1/2)
    assert iae(np.array([])) == 0.0


def test_peak_error_is_the_largest_magnitude_of_either_sign() -> None:
    assert peak_abs_error(np.array([0.5, -2.5, 1.0])) == pytest.approx(2.5)
    assert peak_abs_error(np.array([])) is None


def test_overshoot_counts_from_the_first_cycle_inside_1_cad() -> None:
    assert overshoot_of(np.array([-3.0, -0.8, 0.7, 1.4, 0.1])) == pytest.approx(1.4)
    assert overshoot_of(np.array([-3.0, -0.8, 0.7, 1.4, 0.1]), 0.5) == pytest.approx(0.1)  # inside from k=4


@pytest.mark.parametrize(("period_s", "cycles"), [(CYCLE_1200_RPM_S, 21), (CYCLE_1500_RPM_S, 26)])
def test_the_steady_state_window_is_the_last_2_s_whatever_the_speed(period_s: float, cycles: int) -> None:
    """10 s of cycles: the window t >= t_end - 2 s holds 2 s / period + 1 cycles (both ends inside)."""
    n = round(10.0 / period_s)
    times = _times(n, period_s)
    err = np.where(times >= times[-1] - 2.0 - 1e-9, 0.02, 5.0)  # 5 CAD before the window, 0.02 in it
    err[-1] = -0.04
    ss = steady_state(err, times, times[-1])
    assert ss is not None and ss.cycles == cycles
    assert (ss.min, ss.max) == (pytest.approx(-0.04), pytest.approx(0.02))
    assert ss.mean == pytest.approx((0.02 * (cycles - 1) - 0.04) / cycles)


def test_the_window_ends_at_the_phases_last_event_not_the_cylinders() -> None:
    """A cylinder whose last event is 2.5 s before the phase's end has nothing in the window."""
    times = _times(50, CYCLE_1200_RPM_S)
    assert steady_state(np.zeros(50), times, times[-1] + 2.5) is None
    row = phase_metrics(np.zeros(50), times, times[-1] + 2.5)
    assert row["ss_err_min"] is None and row["err_mean"] is None and row["err_std"] is None


def test_a_phase_without_clocked_cycles_has_no_scores() -> None:
    row = phase_metrics(np.array([]), np.array([]), 10.0)
    assert row["settle_cycles"] is None and row[settle_key(0.1)] is None
    assert row["iae"] is None and row["peak_err"] is None and row["overshoot"] == 0.0


def test_every_tight_band_has_its_own_key() -> None:
    assert TIGHT_BANDS_CAD == (0.5, 0.1)
    assert [settle_key(b) for b in TIGHT_BANDS_CAD] == ["settle_cycles_0p5", "settle_cycles_0p1"]


def test_the_phase_summary_takes_the_worst_cylinder_and_none_if_one_never_settles() -> None:
    times = _times(40, CYCLE_1200_RPM_S)
    fast = phase_metrics(_decay(2.0, 0.5, 40), times, times[-1])  # settles 1, 2, 5 cycles
    slow = phase_metrics(_decay(-4.0, 0.8, 40), times, times[-1])  # 7, 10, 17 cycles
    hover = phase_metrics(np.full(40, 0.3), times, times[-1])  # 0, 0, never
    both = summarise([fast, slow])
    assert (both["settle_cycles_max"], both["settle_cycles_0p5_max"], both["settle_cycles_0p1_max"]) == (
        7,
        10,
        17,
    )
    assert both["peak_err_max"] == pytest.approx(4.0)
    assert both["iae_max"] == pytest.approx(slow["iae"]) and slow["iae"] > fast["iae"]
    assert both["err_mean_min"] == pytest.approx(slow["err_mean"])
    assert both["err_mean_max"] == pytest.approx(fast["err_mean"])
    three = summarise([fast, slow, hover])
    assert three["settle_cycles_max"] == 7 and three["settle_cycles_0p1_max"] is None
    assert three["ss_err_max"] == pytest.approx(0.3) and three["err_std_max"] == pytest.approx(
        slow["err_std"]
    )
