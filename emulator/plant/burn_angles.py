"""CA10, CA50 and CA90 of a heat-release trace on the burn grid: cubic Hermite interpolation with the exact
slopes at the nodes, a few Newton steps per crossing (the closed cycle of ``cylinder.py`` calls it once per
fired cycle).

Compiled with numba (``_cycle_kernels._jit``: no fastmath, the arithmetic of the former Python loop in the
same order, so bit-identical to it); the crossing cells are found with numpy's ``searchsorted`` rules
(:func:`_searchsorted_left`).
"""

from __future__ import annotations

from ._cycle_kernels import _jit

LEVELS = (0.1, 0.5, 0.9)  #: burned-fraction crossings reported (CA10, CA50, CA90)
_NEWTON = 3  # (at most) Newton steps on the cubic Hermite interpolant of the heat release, per crossing


@_jit
def _less(a, b):
    """numpy's sort order of floats: a < b, NaN last."""
    return a < b or (b != b and a == a)


@_jit
def _searchsorted_left(q, k0, k1, k2):
    """``q.searchsorted((k0, k1, k2))`` (side left), numpy's binary search including its narrowing by the
    previous key, so an unsorted ``q`` gives numpy's answer too."""
    n = q.size
    out = [0, 0, 0]
    keys = (k0, k1, k2)
    lo, hi, last = 0, n, k0
    for m in range(3):
        key = keys[m]
        if _less(last, key):
            hi = n
        else:
            lo = 0
            hi = hi + 1 if hi < n else n
        last = key
        while lo < hi:
            mid = lo + ((hi - lo) >> 1)
            if _less(q[mid], key):
                lo = mid + 1
            else:
                hi = mid
        out[m] = lo
    return out[0], out[1], out[2]


@_jit
def _crossing(q, pe, a, fh, lev, j, j_lo, tws, fr, soi_cad, w_s, mws, m1m, lin, hb):
    """CAD aTDC where the Hermite interpolant of ``q`` in burn cell (j - 1, j) reaches ``lev``."""
    y0, y1 = q[j - 1], q[j]
    pj = pe[j - j_lo]
    x = j * w_s - tws
    if not lin:
        x = x**m1m
    d1 = 2.0 * a[j] * (2.0 * fh[j] - y1 - pj) + mws * x * pj
    if j > j_lo:
        pj = pe[j - 1 - j_lo]
        x = (j - 1) * w_s - tws
        if not lin:
            x = x**m1m
        d0 = 2.0 * a[j - 1] * (2.0 * fh[j - 1] - y0 - pj) + mws * x * pj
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
        if hd == 0.0:
            raise ZeroDivisionError("float division by zero")
        t -= (y0 + t * (d0 + t * (c2 + c3 * t)) - lev) / hd
        t = lo if t < lo else (1.0 if t > 1.0 else t)
    return soi_cad + (j - 1 + t) * hb


@_jit
def burn_angles(q, pe, a, fh, qn, j_lo, j_hi, tws, fr, soi_cad, w_s, w_m1, hb):
    """CA10/50/90 (CAD aTDC) of the heat release ``q`` on the burn grid (nodes SOI + j ``hb``), normalised by
    ``qn`` (its value at EVO, not at the last burn node, whose position jumps with SOI).

    Cubic Hermite in the burn cell holding a crossing, h(t) = y0 + d0 t + c2 t^2 + c3 t^3 on [0, 1] with the
    exact slopes d0, d1 (per burn step): dQ/dj = 2 a (F - Q - P (1 - W)) + P m1 w_s x^(m1-1) (1 - W) from SOC,
    0 before. ``pe``: P (1 - W) (premixed pool times the unburned Wiebe fraction) from burn node ``j_lo``, the
    first after SOC, to ``j_hi``; ``a``: half the mixing rate per step; ``fh``: half the injected fraction;
    ``tws``: SOC in burn steps x ``w_s`` (the Wiebe scale per step), ``w_m1`` the Wiebe exponent m + 1;
    ``fr``: SOC's fraction of its cell (Q is 0 before it).
    """
    l0, l1, l2 = LEVELS[0] * qn, LEVELS[1] * qn, LEVELS[2] * qn
    b0, b1, b2 = _searchsorted_left(q, l0, l1, l2)
    mws, m1m = w_m1 * w_s, w_m1 - 1.0
    lin = m1m == 1.0  # Wiebe m = 1 (the shipped engines): x^(m1-1) = x, no pow
    cas = [0.0, 0.0, 0.0]
    levs = (l0, l1, l2)
    brk = (b0, b1, b2)
    for m in range(3):
        j = brk[m]
        j = j_lo if j < j_lo else (j_hi if j > j_hi else j)
        cas[m] = _crossing(q, pe, a, fh, levs[m], j, j_lo, tws, fr, soi_cad, w_s, mws, m1m, lin, hb)
    return cas[0], cas[1], cas[2]
