"""Generic least-squares tools of the calibration (numpy only, deterministic).

- :func:`levenberg_marquardt`: minimise ``sum(r(p)**2)`` of any residual function, with a given
  Jacobian or a central-difference one.
- :func:`bounded` / :func:`unbounded`: a parameter kept inside ``(lo, hi)`` by the map
  ``x = mid + half tanh(u)``; the solver works on the unbounded ``u``.
- :func:`lstsq_scaled`: linear least squares with column scaling (the log-linear start values).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FitInfo",
    "bounded",
    "finite_difference_jacobian",
    "levenberg_marquardt",
    "lstsq_scaled",
    "unbounded",
]

Residual = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class FitInfo:
    """Result of :func:`levenberg_marquardt`: iterations, final RMSE and whether it converged."""

    iterations: int
    rmse: float
    converged: bool


def finite_difference_jacobian(fun: Residual, p: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian ``d fun / d p`` (step ``1e-6 max(1, |p_i|)`` per parameter).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(fun(p)), len(p))``, in the residual's unit per parameter unit.
    """
    cols = []
    for i in range(p.size):
        h = 1e-6 * max(1.0, abs(float(p[i])))
        pp, pm = p.copy(), p.copy()
        pp[i] += h
        pm[i] -= h
        cols.append((fun(pp) - fun(pm)) / (2.0 * h))
    return np.column_stack(cols)


def levenberg_marquardt(
    fun: Residual,
    p0: np.ndarray,
    *,
    jac: Residual | None = None,
    max_iter: int = 200,
    ftol: float = 1e-12,
    xtol: float = 1e-12,
) -> tuple[np.ndarray, FitInfo]:
    """Minimise ``sum(fun(p)**2)`` by Levenberg-Marquardt.

    Damped Gauss-Newton steps ``(J^T J + lam diag(J^T J)) dp = -J^T r`` (Marquardt's diagonal
    scaling); ``lam`` starts at 1e-3, shrinks by 3 after an accepted step and grows by 4 after a
    rejected one. Stops on a small relative cost decrease or step, when no downhill step is left
    (``lam > 1e12``: counted as converged) or after ``max_iter`` steps.

    Parameters
    ----------
    fun : callable
        Residual vector of the parameters (any units; the RMSE is in the residual's unit).
    p0 : numpy.ndarray
        Start parameters.
    jac : callable, optional
        Jacobian of ``fun`` (shape ``(residuals, parameters)``); default
        :func:`finite_difference_jacobian`.
    max_iter : int
        Maximum number of accepted or rejected steps.
    ftol, xtol : float
        Stop when the relative cost decrease or the relative step falls below these.

    Returns
    -------
    p : numpy.ndarray
        Parameters at the minimum found.
    info : FitInfo
    """
    jacobian = jac if jac is not None else (lambda q: finite_difference_jacobian(fun, q))
    p = np.asarray(p0, dtype=float).copy()
    r = fun(p)
    cost = float(r @ r)
    lam = 1e-3
    converged = False
    it = 0
    jmat = jacobian(p)
    for it in range(1, max_iter + 1):  # noqa: B007
        a = jmat.T @ jmat
        g = jmat.T @ r
        diag = np.maximum(np.diag(a), 1e-12 * max(1.0, float(np.max(np.diag(a)))))
        try:
            dp = np.linalg.solve(a + lam * np.diag(diag), -g)
        except np.linalg.LinAlgError:
            lam *= 10.0
            continue
        p_new = p + dp
        r_new = fun(p_new)
        cost_new = float(r_new @ r_new) if np.all(np.isfinite(r_new)) else math.inf
        if cost_new < cost:
            small_f = (cost - cost_new) <= ftol * cost
            small_x = float(np.linalg.norm(dp)) <= xtol * (float(np.linalg.norm(p)) + xtol)
            p, r, cost = p_new, r_new, cost_new
            lam = max(lam / 3.0, 1e-12)
            if small_f or small_x:
                converged = True
                break
            jmat = jacobian(p)
        else:
            lam *= 4.0
            if lam > 1e12:
                converged = True  # no downhill step left at machine precision
                break
    return p, FitInfo(iterations=it, rmse=math.sqrt(cost / max(1, r.size)), converged=converged)


def bounded(u: float, lo: float, hi: float) -> float:
    """The parameter ``lo + (hi - lo)(1 + tanh(u))/2`` in ``(lo, hi)`` for an unbounded ``u``."""
    return (lo + hi) / 2.0 + (hi - lo) / 2.0 * math.tanh(u)


def unbounded(x: float, lo: float, hi: float) -> float:
    """Inverse of :func:`bounded`; ``x`` at or beyond a bound maps to the value at 99.9 % of the way."""
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    return math.atanh(min(max((x - mid) / half, -0.999), 0.999))


def lstsq_scaled(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least-squares solution of ``a x = b`` with the columns of ``a`` scaled to unit norm first."""
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    x = np.linalg.lstsq(a / scale, b, rcond=None)[0]
    return x / scale
