"""Compiled (numba) loops of the closed cycle (:mod:`emulator.plant.cylinder`), between its numpy calls.

The physics is documented in :mod:`emulator.plant.cylinder`, :mod:`emulator.plant.ignition` and
:mod:`emulator.plant.burn_angles`; this module holds only the elementwise passes, running sums and scalar
loops of :meth:`CylinderModel.cycle`, each the operation the numpy / Python code did, in the same order
(no fastmath: no reassociation, no fused multiply-add; ``math.exp`` and ``math.log`` are libm's calls as
in CPython), so the results are bit-identical. What stays numpy in ``cycle``: the array ``exp`` and
``power`` (numpy's SIMD versions round differently from libm), the pairwise sum of the wall heat and the
two dot products (BLAS), so every kernel here ends where one of those starts.

Errors as the Python code raised them: a scalar ``math.exp`` of a finite argument that overflows raises
``OverflowError("math range error")``, ``math.log`` of a value <= 0 ``ValueError("math domain error")``, a
scalar division by zero ``ZeroDivisionError("float division by zero")``, ``int`` of a NaN / infinite burn
step ``ValueError`` / ``OverflowError``; array arithmetic follows numpy (``error_model="numpy"``: inf /
NaN, no exception).

Caching as in :mod:`emulator.plant._kernels` (``cache=True``, keyed by this file; every function the
kernels call is defined here).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_INF = math.inf


def _jit(f):
    """``numba.njit(cache=True, error_model="numpy")``, without the disk cache where none is writable."""
    try:
        return numba.njit(cache=True, error_model="numpy")(f)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available" (read-only tree + home)
        return numba.njit(error_model="numpy")(f)


@_jit
def _exp(x):
    """``math.exp`` with CPython's overflow error (a finite argument whose result is infinite)."""
    r = math.exp(x)
    if r == _INF and x != _INF:
        raise OverflowError("math range error")
    return r


@_jit
def _knock_rate(p, tp, ea_iv):
    """1/tau / k = exp(tp ln p - ea_iv / p) of the knock integral (``ignition.py``), CPython's errors."""
    if not p > 0.0 and p == p:  # p <= 0: math.log raises (NaN passes, as in CPython)
        raise ValueError("math domain error")
    return _exp(tp * math.log(p) - ea_iv / p)


@_jit
def knock_window(m, inv_v, i0, frac, c0, c1, c2, h, ea_mr, tp, i_stop):
    """Knock integral over the SOI cell and on to at most grid point ``i_stop`` (``KnockIntegral.soc``).

    ``m`` (3, n): the motored basis, ``inv_v`` (n,) 1/V, ``frac`` SOI's fraction of cell ``i0``.
    Returns (i, acc, prev, target): the integral from point i0 to point i and to point i - 1, and the
    value where SOC lies.
    """
    p = c0 * m[0, i0] + c1 * m[1, i0] + c2 * m[2, i0]
    r0 = _knock_rate(p, tp, ea_mr * inv_v[i0])
    p = c0 * m[0, i0 + 1] + c1 * m[1, i0 + 1] + c2 * m[2, i0 + 1]
    r1 = _knock_rate(p, tp, ea_mr * inv_v[i0 + 1])
    acc = (r0 + r1) * h
    target = frac * acc + 1.0
    prev = 0.0
    i = i0 + 1
    while acc < target and i < i_stop:
        i += 1
        p = c0 * m[0, i] + c1 * m[1, i] + c2 * m[2, i]
        r0, r1 = r1, _knock_rate(p, tp, ea_mr * inv_v[i])
        prev, acc = acc, acc + (r0 + r1) * h
    return i, acc, prev, target


@_jit
def mixing_rate_log(a, fh, tau, h1s, e1s, v13, nb, dur, half_per_dur, kr, kr_after, ln_a):
    """Half the injected fraction ``fh`` = min(tau, D) (0.5 / D) and ln of half the mixing rate ``a`` on
    the burn grid (before numpy's exp): kr h1s while injecting (tau <= D), kr_after e1s after, x V^(-1/3),
    + ln_a. Returns the burn nodes with tau <= D."""
    for j in range(nb):
        t = tau[j]
        fh[j] = (t if t < dur else dur) * half_per_dur  # np.minimum (tau is never NaN)
    lo, hi = 0, nb  # bisect_right(tau, dur)
    while lo < hi:
        mid = (lo + hi) // 2
        if dur < tau[mid]:
            hi = mid
        else:
            lo = mid + 1
    jd = lo
    for j in range(jd):
        a[j] = h1s[j] * kr
    for j in range(jd, nb):
        a[j] = e1s[j] * kr_after
    for j in range(nb):
        a[j] = a[j] * v13[j] + ln_a
    return jd


@_jit
def rate_integral(a, big_a, nb):
    """A_j = sum of the step means a_i+1 + a_i up to node j (A_0 = 0 stays), before numpy's exp."""
    s = a[1] + a[0]
    big_a[1] = s
    for j in range(2, nb):
        s = s + (a[j] + a[j - 1])
        big_a[j] = s


@_jit
def heat_release_burn_grid(fh, a, big_a, e_a, fm, big_j, q, pe, jbs, nb, soc, soi, hb, bp, w_s, w_m1):
    """Injected step means ``fm``, J (integrating factor x fuel), the premixed pool at SOC and the heat
    release Q on the burn grid without the premixed Wiebe term, and the Wiebe argument in ``pe``
    (-(x w_scale)^2 for m = 1, else x w_scale for numpy's power).

    Returns (premix, ks, fr, tws): the pool, SOC's burn cell and fraction of it, SOC x w_scale in steps.
    """
    s = 0.0
    for j in range(nb - 1):
        f = fh[j + 1] + fh[j]
        fm[j] = f
        inc = (e_a[j + 1] - e_a[j]) * f
        s = inc if j == 0 else s + inc
        big_j[j + 1] = s
    ts = (soc - soi) / hb  # SOC in burn steps after SOI
    if ts != ts:
        raise ValueError("cannot convert float NaN to integer")
    if ts == _INF or ts == -_INF:
        raise OverflowError("cannot convert float infinity to integer")
    ks = int(ts)
    if ks < 0 or ks + 1 >= nb:
        raise IndexError("index out of range")
    fr = ts - ks
    ak = a[ks] + a[ks + 1]
    fk = fm[ks]
    jb_sum, e_prev = 0.0, 1.0
    for j in range(ks):
        e_j = _exp(bp * big_a[j + 1])
        jb_sum += (e_j - e_prev) * fm[j]
        e_prev = e_j
    if e_prev == 0.0:
        raise ZeroDivisionError("float division by zero")
    m_k = jb_sum / e_prev
    premix = fk + (m_k - fk) * _exp(-bp * ak * fr)
    e_soc = _exp(big_a[ks] + ak * fr)
    j_soc = big_j[ks] + (e_soc - e_a[ks]) * fk
    j_lo = ks + 1
    for j in range(j_lo):
        q[j] = 0.0
    c = j_soc - premix * e_soc
    for j in range(j_lo, nb):
        q[j] = (big_j[j] - c) / e_a[j]
    tws = ts * w_s
    sq = w_m1 == 2.0
    for j in range(j_lo, nb):
        x = jbs[j] - tws
        pe[j - j_lo] = -(x * x) if sq else x
    return premix, ks, fr, tws


@_jit
def _interp_cell(x, x0, x1, f0, f1):
    """numpy.interp's value at ``x`` in its cell x0 <= x < x1 (values f0, f1): its arithmetic, its NaN
    fall-back to the other end of the cell. Scalars only: a call with array arguments would count their
    references up and down (about 10 ns per call)."""
    if x0 == x:
        return f0
    slope = (f1 - f0) / (x1 - x0)
    r = slope * (x - x0) + f0
    if r != r:
        r = slope * (x - x1) + f1
        if r != r and f0 == f1:
            r = f0
    return r


@_jit
def _interp(x, xp, fp, nxp):
    """numpy.interp(x, xp, fp) at one point (numpy's arithmetic and edge rules; xp strictly increasing)."""
    if x != x:
        return x
    if x < xp[0]:
        return fp[0]
    last = nxp - 1
    if x >= xp[last]:
        return fp[last]
    lo, hi = 0, last  # xp[lo] <= x < xp[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x >= xp[mid]:
            lo = mid
        else:
            hi = mid
    return _interp_cell(x, xp[lo], xp[lo + 1], fp[lo], fp[lo + 1])


@_jit
def heat_onto_pressure_grid(pe, q, premix, j_lo, nb, th, tau_th, bf1, cf, both, bdq, k, q_s, av1, av0,
                            t_wall, u, g, z, s, z_max):
    """The heat release onto the pressure grid and the fired Woschni factors before numpy's power.

    Premixed Wiebe term P (1 - W) (``pe`` x premix, kept in ``pe``) off Q; Q interpolated onto the grid
    from point k - 1 (0 there); its B dQ per step (``bdq`` from step k - 1) and the pressure rise (running
    sum x C) added to P3 (``both[:n]``); u = P3^0.25 (P3 V^0.45 A - T_wall V^-0.55 A); from point s
    z = clip(g P3 + (1 - g P_mot), 1, z_max) (``both[n:]`` holds 1 - g P_mot). Returns the heat release
    at EVO (fraction of the fuel).
    """
    for i in range(nb - j_lo):
        p = pe[i] * premix
        pe[i] = p
        q[j_lo + i] = q[j_lo + i] - p
    n = th.size
    prev = 0.0  # point k - 1: at or before SOC, no heat yet
    cum = 0.0
    last, lo = nb - 1, 0
    for m in range(k, n):  # numpy.interp(th[k:], tau_th, q): th increases, so the cell only moves on
        t = th[m]
        if t < tau_th[0]:
            x = q[0]
        elif t >= tau_th[last]:
            x = q[last]
        else:
            while tau_th[lo + 1] <= t:
                lo += 1
            x = _interp_cell(t, tau_th[lo], tau_th[lo + 1], q[lo], q[lo + 1])
        d = ((x - prev) * q_s) * bf1[m - 1]
        bdq[m - 1] = d
        cum = d if m == k else cum + d
        both[m] = both[m] + cum * cf[m]
        prev = x
    for m in range(n):
        p = both[m]
        u[m] = math.sqrt(math.sqrt(p)) * (p * av1[m] - av0[m] * t_wall)
    for m in range(s, n):
        zz = both[m] * g + both[n + m]
        zz = 1.0 if zz < 1.0 else zz
        z[m - s] = z_max if zz > z_max else zz
    return prev


@_jit
def wall_steps(u, z, s, step):
    """u x z^0.8 from point s (``z`` after numpy's power), then the step sums u_i+1 + u_i."""
    n = u.size
    for m in range(s, n):
        u[m] = u[m] * z[m - s]
    for j in range(n - 1):
        step[j] = u[j + 1] + u[j]


@_jit
def pressure_trace(step, bf1, loss, bdq, k, p0, cf1, acc):
    """Scaled pressure P at points 1..n-1 (``acc``): running sum of the wall-loss and heat-release steps
    from the IVC state p0, x C. Returns the largest P (numpy's argmax: the first NaN wins)."""
    s = 0.0
    for j in range(step.size):
        v = (step[j] * bf1[j]) * loss
        if j >= k - 1:
            v = v + bdq[j]
        if j == 0:
            v = v + p0
            s = v
        else:
            s = s + v
        acc[j] = s * cf1[j]
    best = acc[0]
    if best != best:
        return best
    for j in range(1, acc.size):
        v = acc[j]
        if v > best:
            best = v
        elif v != v:
            return v
    return best


def load() -> None:
    """Call every kernel once on a tiny problem with the argument types ``cycle`` uses: numba loads them
    from its cache here (~0.1 s once per process, ~2 s to compile after a change of this file), not at
    the first cycle of a real-time loop."""
    from .burn_angles import burn_angles  # the CA10/50/90 kernel (its own file), loaded here too

    n = 8
    one, zero = np.ones(n), np.zeros(n)
    m = np.ones((3, n))
    knock_window(m, one, 0, 0.5, 1.0, 0.0, 0.0, 0.5, 0.0, 1.0, n - 1)
    a, big_a, e_a, fh, fm, big_j, q, pe = (np.zeros(n) for _ in range(8))
    mixing_rate_log(a, fh, np.arange(n, dtype=np.float64), one, one, one, n, 2.0, 0.25, 1.0, 1.0, 0.0)
    rate_integral(a, big_a, n)
    premix, ks, fr, tws = heat_release_burn_grid(fh, a, big_a, one, fm, big_j, q, pe, zero, n, 0.5, 0.0, 1.0,
                                                 0.4, 1.0, 2.0)
    both, bdq, u, z = np.ones(2 * n), np.zeros(n - 1), np.zeros(n), np.ones(n)
    th = np.arange(n, dtype=np.float64)
    x_end = heat_onto_pressure_grid(pe, q, premix, ks + 1, n, th, th, one, one, both, bdq, 1, 1.0, one, one,
                                    1.0, u, 1.0, z, 0, 2.0)
    step, acc = np.zeros(n - 1), np.zeros(n - 1)
    wall_steps(u, z, 0, step)
    pressure_trace(step, one, 1.0, bdq, 1, 1.0, one, acc)
    burn_angles(q, pe, a, fh, x_end, ks + 1, n - 1, tws, fr, 0.0, 1.0, 2.0, 1.0)
