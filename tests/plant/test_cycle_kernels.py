"""The closed cycle's compiled loops (``emulator/plant/_cycle_kernels.py``, ``burn_angles.py``) repeat numpy's
and CPython's arithmetic: the numpy functions they stand in for give the same bits, and the scalar math
raises CPython's errors (the plant's outputs must not move by a bit when a loop is compiled)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.plant import _cycle_kernels as ck
from emulator.plant.burn_angles import _searchsorted_left


def _bits(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).view(np.int64)


@pytest.mark.parametrize("seed", range(20))
def test_interp_at_one_point_gives_numpy_interp_to_the_last_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    xp = np.cumsum(rng.uniform(0.01, 2.0, 50)) - 30.0
    fp = np.cumsum(rng.normal(0.0, 1.0, 50))
    fp[7] = fp[8]  # a flat cell
    x = np.concatenate([rng.uniform(-40.0, 80.0, 400), xp[::5], [xp[0], xp[-1], np.nan]])
    ours = np.array([ck._interp(float(v), xp, fp, xp.size) for v in x])
    assert np.array_equal(_bits(ours), _bits(np.interp(x, xp, fp)))


def test_interp_next_to_an_infinite_value_takes_numpys_other_direction() -> None:
    xp, fp = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, np.inf, np.inf, 1.0])
    x = np.array([0.5, 1.5, 2.5, 1.0])
    ours = np.array([ck._interp(float(v), xp, fp, 4) for v in x])
    assert np.array_equal(_bits(ours), _bits(np.interp(x, xp, fp)))


@pytest.mark.parametrize("kind", ["sorted", "unsorted", "with NaN", "descending keys"])
def test_searchsorted_left_gives_numpys_indices_for_any_array(kind: str) -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = np.sort(rng.uniform(0.0, 1.0, 40))
        keys = np.array([0.1, 0.5, 0.9]) * rng.uniform(0.5, 1.2)
        if kind == "unsorted":
            q = rng.uniform(0.0, 1.0, 40)
        elif kind == "with NaN":
            q[rng.integers(0, 40, 3)] = np.nan
        elif kind == "descending keys":
            keys = keys[::-1].copy()
        assert _searchsorted_left(q, *keys.tolist()) == tuple(np.searchsorted(q, keys).tolist())


def test_rate_integral_is_numpys_running_sum_of_the_step_means() -> None:
    a = np.random.default_rng(5).uniform(0.0, 0.3, 120)
    big_a = np.zeros(120)
    ck.rate_integral(a, big_a, 120)
    assert big_a[0] == 0.0
    assert np.array_equal(_bits(big_a[1:]), _bits(np.add.accumulate(a[1:] + a[:-1])))


def test_a_knock_rate_of_a_non_positive_pressure_raises_math_domain_error_as_cpython() -> None:
    with pytest.raises(ValueError, match="^math domain error$"):
        ck._knock_rate(0.0, 1.0, 1.0)
    assert math.isnan(ck._knock_rate(math.nan, 1.0, 1.0))  # math.log(nan) is nan, no error


def test_an_overflowing_scalar_exp_raises_math_range_error_as_cpython() -> None:
    with pytest.raises(OverflowError, match="^math range error$"):
        math.exp(800.0)
    with pytest.raises(OverflowError, match="^math range error$"):
        ck._exp(800.0)
    assert ck._exp(math.inf) == math.inf  # an infinite argument is no overflow (CPython: inf)


def test_the_pressure_trace_reports_a_nan_as_its_peak_as_numpys_argmax_does() -> None:
    n = 10
    step, acc = np.ones(n), np.empty(n)
    step[4] = np.nan
    peak = ck.pressure_trace(step, np.ones(n), 1.0, np.zeros(n), 1, 0.0, np.ones(n), acc)
    assert math.isnan(peak) and math.isnan(acc.item(acc.argmax()))
