"""bench.calibration.solver: a generic Levenberg-Marquardt and the bounded-parameter map."""

from __future__ import annotations

import numpy as np
import pytest

from bench.calibration.solver import (
    bounded,
    finite_difference_jacobian,
    levenberg_marquardt,
    lstsq_scaled,
    unbounded,
)

X = np.linspace(0, 2, 40)
Y = 3.0 * np.exp(-1.7 * X) + 0.5


def _residual(p: np.ndarray) -> np.ndarray:
    return p[0] * np.exp(p[1] * X) + p[2] - Y


def _jacobian(p: np.ndarray) -> np.ndarray:
    e = np.exp(p[1] * X)
    return np.column_stack([e, p[0] * X * e, np.ones_like(X)])


def test_fits_an_exponential_with_a_finite_difference_jacobian() -> None:
    p, info = levenberg_marquardt(_residual, np.array([1.0, -0.5, 0.0]))
    assert info.converged and info.rmse < 1e-9
    assert np.allclose(p, [3.0, -1.7, 0.5], atol=1e-7)


def test_fits_an_exponential_with_a_given_jacobian() -> None:
    p, info = levenberg_marquardt(_residual, np.array([1.0, -0.5, 0.0]), jac=_jacobian)
    assert info.converged and np.allclose(p, [3.0, -1.7, 0.5], atol=1e-7)


def test_finite_difference_jacobian_matches_the_analytic_one() -> None:
    p = np.array([2.0, -1.0, 0.3])
    assert np.allclose(finite_difference_jacobian(_residual, p), _jacobian(p), rtol=1e-7, atol=1e-8)


def test_stops_after_max_iter() -> None:
    _, info = levenberg_marquardt(_residual, np.array([1.0, -0.5, 0.0]), max_iter=2)
    assert info.iterations == 2 and not info.converged


@pytest.mark.parametrize("u", [-5.0, -1.0, 0.0, 2.5])
def test_a_bounded_parameter_stays_inside_its_range(u: float) -> None:
    assert 1.2 <= bounded(u, 1.2, 1.4) <= 1.4


def test_unbounded_inverts_bounded_inside_the_range() -> None:
    assert bounded(unbounded(1.33, 1.2, 1.4), 1.2, 1.4) == pytest.approx(1.33, abs=1e-12)


def test_a_start_value_on_a_bound_maps_just_inside() -> None:
    assert bounded(unbounded(1.2, 1.2, 1.4), 1.2, 1.4) == pytest.approx(1.2 + 0.0001, abs=1e-9)


def test_scaled_least_squares_solves_badly_scaled_columns() -> None:
    a = np.column_stack([np.ones(5), 1e6 * np.arange(5.0)])
    assert np.allclose(lstsq_scaled(a, 2.0 + 3e6 * np.arange(5.0)), [2.0, 3.0])
