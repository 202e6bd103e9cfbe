"""The sweep's design: a seeded, space-filling set of operating points over the paper's Table 2 ranges.

The design depends only on ``(points, seed)``: a maximin Latin hypercube on the unit cube, scaled to
:data:`RANGES` and rounded to 6 decimals.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DESIGN_KEYS", "RANGES", "design", "maximin_lhs"]

#: Paper Table 2 ranges as (scenario key, low, high, unit). ``soi_cad`` is the ECU override.
RANGES: tuple[tuple[str, float, float, str], ...] = (
    ("speed_rpm", 1200.0, 1500.0, "rpm"),
    ("charge_temp_K", 302.52, 333.29, "K"),
    ("boost_bar", 1.43, 2.97, "bar absolute"),
    ("phi", 0.5, 0.9, "-"),
    ("egr", 0.0, 0.5, "fraction"),
    ("soi_cad", -10.0, 0.0, "CAD aTDC"),
)
DESIGN_KEYS: tuple[str, ...] = tuple(r[0] for r in RANGES)


def maximin_lhs(n: int, dims: int, seed: int, candidates: int = 32) -> np.ndarray:
    """Maximin Latin hypercube on the unit cube.

    Draws ``candidates`` random Latin hypercubes (each dimension has exactly one point per stratum
    ``[k/n, (k+1)/n)``, jittered inside it) from ``numpy.random.default_rng(seed)`` and keeps the one
    whose smallest pairwise distance is largest.

    Parameters
    ----------
    n : int
        Number of points (>= 1).
    dims : int
        Number of dimensions (>= 1).
    seed : int
        Seed; the result depends only on ``(n, dims, seed, candidates)``.
    candidates : int
        Number of Latin hypercubes compared.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, dims)``, values in [0, 1) (dimensionless).
    """
    rng = np.random.default_rng(seed)
    best: np.ndarray | None = None
    best_d = -1.0
    for _ in range(candidates):
        perm = np.argsort(rng.random((dims, n)), axis=1).T  # (n, dims): one stratum per point
        u = (perm + rng.random((n, dims))) / n
        if n > 1:
            diff = u[:, None, :] - u[None, :, :]
            d2 = np.einsum("ijk,ijk->ij", diff, diff)
            np.fill_diagonal(d2, np.inf)
            dmin = float(np.sqrt(d2.min()))
        else:
            dmin = 0.0
        if dmin > best_d:
            best, best_d = u, dmin
    assert best is not None
    return best


def design(points: int = 288, seed: int = 0) -> list[dict[str, float]]:
    """Operating points over the paper's Table 2 ranges (maximin Latin hypercube).

    Parameters
    ----------
    points : int
        Number of operating points.
    seed : int
        Design seed (non-negative).

    Returns
    -------
    list of dict
        One dict per point with keys ``speed_rpm`` (rpm), ``charge_temp_K`` (K), ``boost_bar`` (bar
        absolute), ``phi`` (-), ``egr`` (fraction), ``soi_cad`` (CAD aTDC), rounded to 6 decimals.
    """
    u = maximin_lhs(points, len(RANGES), seed)
    out = []
    for row in u:
        out.append(
            {
                key: round(lo + (hi - lo) * float(x), 6)
                for (key, lo, hi, _), x in zip(RANGES, row, strict=True)
            }
        )
    return out
