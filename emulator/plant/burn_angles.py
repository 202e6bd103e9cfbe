"""CA10, CA50 and CA90 of a heat-release trace on the burn grid: cubic Hermite interpolation with the exact
slopes at the nodes, a few Newton steps per crossing (the closed cycle of ``cylinder.py`` calls it once per
fired cycle)."""

from __future__ import annotations

import numpy as np

LEVELS = (0.1, 0.5, 0.9)  #: burned-fraction crossings reported (CA10, CA50, CA90)
_LEVELS = np.array(LEVELS)
_NEWTON = 3  # (at most) Newton steps on the cubic Hermite interpolant of the heat release, per crossing


def burn_angles(Q: np.ndarray, pe: np.ndarray, a: np.ndarray, fh: np.ndarray, qn: float, j_lo: int, j_hi: int,
                tws: float, fr: float, soi_cad: float, w_s: float, w_m1: float,
                hb: float) -> tuple[float, float, float]:
    """CA10/50/90 (CAD aTDC) of the heat release ``Q`` on the burn grid (nodes SOI + j ``hb``), normalised by
    ``qn`` (its value at EVO, not at the last burn node, whose position jumps with SOI).

    Cubic Hermite in the burn cell holding a crossing, h(t) = y0 + d0 t + c2 t^2 + c3 t^3 on [0, 1] with the
    exact slopes d0, d1 (per burn step): dQ/dj = 2 a (F - Q - P (1 - W)) + P m1 w_s x^(m1-1) (1 - W) from SOC,
    0 before. ``pe``: P (1 - W) (premixed pool times the unburned Wiebe fraction) from burn node ``j_lo``, the
    first after SOC, to ``j_hi``; ``a``: half the mixing rate per step; ``fh``: half the injected fraction;
    ``tws``: SOC in burn steps x ``w_s`` (the Wiebe scale per step), ``w_m1`` the Wiebe exponent m + 1;
    ``fr``: SOC's fraction of its cell (Q is 0 before it).
    """
    brk = Q.searchsorted(_LEVELS * qn).tolist()
    mws, m1m = w_m1 * w_s, w_m1 - 1.0
    lin = m1m == 1.0  # Wiebe m = 1 (the shipped engines): x^(m1-1) = x, no pow
    cas = []
    for m_, j in enumerate(brk):
        j = j_lo if j < j_lo else (j_hi if j > j_hi else j)
        lev = LEVELS[m_] * qn
        y0, y1 = Q.item(j - 1), Q.item(j)
        pj = pe.item(j - j_lo)
        x = j * w_s - tws
        if not lin:
            x = x**m1m
        d1 = 2.0 * a.item(j) * (2.0 * fh.item(j) - y1 - pj) + mws * x * pj
        if j > j_lo:
            pj = pe.item(j - 1 - j_lo)
            x = (j - 1) * w_s - tws
            if not lin:
                x = x**m1m
            d0 = 2.0 * a.item(j - 1) * (2.0 * fh.item(j - 1) - y0 - pj) + mws * x * pj
            lo = 0.0
        else:
            d0 = 0.0
            lo = fr  # Q is 0 up to SOC inside the first cell
        dy = y1 - y0
        c2 = 3.0 * dy - 2.0 * d0 - d1
        c3 = d0 + d1 - 2.0 * dy
        c2x2, c3x3 = 2.0 * c2, 3.0 * c3
        eps_h = 1e-12 * (dy + 1e-30)
        t = (lev - y0) / dy if dy > 0.0 else 1.0
        t = lo if t < lo else (1.0 if t > 1.0 else t)
        for _ in range(_NEWTON):
            hd = d0 + t * (c2x2 + c3x3 * t)
            if hd <= eps_h:
                break
            t -= (y0 + t * (d0 + t * (c2 + c3 * t)) - lev) / hd
            t = lo if t < lo else (1.0 if t > 1.0 else t)
        cas.append(soi_cad + (j - 1 + t) * hb)
    return cas[0], cas[1], cas[2]
