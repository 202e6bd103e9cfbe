"""Compiled (numba) scalar kernels of the gas exchange: the per-step loop EVO -> IVC and the branch pressure.

The physics and the per-step arithmetic are documented in :mod:`emulator.plant.gas_exchange`; this module
holds only the loops, on plain floats and float64 / int64 arrays (no Python objects), so that numba compiles
them to machine code. ``cache=True``: the compiled code is stored next to this file in ``__pycache__`` (or,
where that is not writable, in numba's user-wide cache, ``NUMBA_CACHE_DIR`` if set), keyed by the content of
this file, so only the first process after a change of this file compiles (a few seconds); later processes
load it (tens of ms, at the first call).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_PR_LIN = 0.99  # Psi is linear in pr above this pressure ratio (see gas_exchange's module docstring)


def _jit(f):
    """``numba.njit(cache=True)``, or without the disk cache where no cache directory is writable."""
    try:
        return numba.njit(cache=True)(f)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available" (read-only tree + home)
        return numba.njit(f)


@_jit
def _psi(pr, prc, c1, inv_g, two_ig, gp1, psc, psl):
    """Orifice flow function Psi(pr) and dPsi/dpr (choked, isentropic, linear near pr = 1)."""
    if pr <= prc:
        return psc, 0.0
    if pr < _PR_LIN:
        s = pr**inv_g
        cs = c1 * s
        psi = math.sqrt(cs * (s - pr))
        return psi, cs * (two_ig * s / pr - gp1) / (2.0 * psi)
    return psl * (1.0 - pr), -psl


@_jit
def gas_exchange(kind, tab, p_b, gc, p_evo, t_evo, x_o2_evo, p_im, t_im, x_o2_im, t_em, x_o2_em, t_wall,
                 dts, wq):
    """Integrate one cylinder EVO -> IVC (see ``GasExchangeModel.run``); returns the GasExchangeOut fields.

    ``kind`` (n,) int: valve state per step (0 closed, 1 exhaust, 2 intake, 3 both); ``tab`` (7, n): per step
    R/V_j+1, isentropic E factor, 1 - factor, C_D A exhaust / sqrt(R), C_D A intake / sqrt(R), Woschni hA,
    dtheta (CAD); ``p_b`` (n,) exhaust pressure at the valve (read where the exhaust valve is open); ``gc``:
    R, gamma, c_v, 2 g/(g-1), critical pressure ratio, Psi*, slope of the linear Psi, V_EVO, V_IVC;
    ``dts`` s per CAD, ``wq`` the speed factor of the Woschni heat (J/K per step per hA p^0.8 T^-0.55).
    """
    R, g, cv, c1, prc, psc, psl, v_evo, v_ivc = gc[0], gc[1], gc[2], gc[3], gc[4], gc[5], gc[6], gc[7], gc[8]
    inv_g = 1.0 / g
    inv_cv = 1.0 / cv
    gp1 = 1.0 + inv_g
    two_ig = 2.0 * inv_g
    sqrt = math.sqrt
    m = p_evo * v_evo / (R * t_evo)
    E = m * t_evo  # m T (kg K); U = cv E
    mb, mo = m, m * x_o2_evo
    m0, u0 = m, cv * E
    # intake-port buffer (gas pushed back during the overlap), re-enters first
    bm = bE = bb = bo = 0.0
    m_in = m_ex = h_in = h_ex = work = q_wall = 0.0
    kin = 1.0 / sqrt(t_im)  # x C_D A / sqrt(R) from the table: 1 / sqrt(R T)
    kem = 1.0 / sqrt(t_em)
    gtem = g * t_em
    xb = xo = 0.0
    for j in range(kind.size):
        kd = kind[j]
        c = tab[0, j]
        work += E * tab[2, j]
        E *= tab[1, j]
        T = E / m
        # wall heat (explicit, Woschni gas-exchange C1): p^0.8 T^-0.55 = (p/T)^0.8 T^0.25
        sT = sqrt(T)
        q = tab[5, j] * wq * (c * m) ** 0.8 * sqrt(sT) * (t_wall - T)  # J into the gas
        qc = q * inv_cv
        q_wall -= q
        if kd == 0:  # both valves closed: compression/expansion with wall heat only
            E += qc
            continue
        p = c * E
        dt = tab[6, j] * dts
        gdt = g * dt
        # valve flows linearised in p, solved implicitly with the energy equation: p + dp = c (E + ...)
        a_num = E + qc
        a_den = 1.0
        Fe = De = Fi = Di = 0.0
        if kd & 1:  # exhaust valve
            ce = tab[3, j]
            pm = p_b[j]
            if pm >= p:  # inflow from the branch
                psi, dpsi = _psi(p / pm, prc, c1, inv_g, two_ig, gp1, psc, psl)
                k = ce * kem
                Fe, De = k * pm * psi, k * dpsi
                w_ = gdt * t_em
            else:
                pr = pm / p
                psi, dpsi = _psi(pr, prc, c1, inv_g, two_ig, gp1, psc, psl)
                k = -ce / sT  # ce: C_D A / sqrt(R)
                Fe, De = k * p * psi, k * (psi - pr * dpsi)
                w_ = gdt * T
            a_num += w_ * (Fe - De * p)
            a_den -= c * w_ * De
        if kd & 2:  # intake valve
            ci = tab[4, j]
            if p_im >= p:
                psi, dpsi = _psi(p / p_im, prc, c1, inv_g, two_ig, gp1, psc, psl)
                if bm > 0.0:
                    Ti = bE / bm
                    k = ci / sqrt(Ti)
                else:
                    Ti = t_im
                    k = ci * kin
                Fi, Di = k * p_im * psi, k * dpsi
            else:
                pr = p_im / p
                psi, dpsi = _psi(pr, prc, c1, inv_g, two_ig, gp1, psc, psl)
                Ti = T
                k = -ci / sT  # ci: C_D A / sqrt(R)
                Fi, Di = k * p * psi, k * (psi - pr * dpsi)
            w_ = gdt * Ti
            a_num += w_ * (Fi - Di * p)
            a_den -= c * w_ * Di
        dp = c * a_num / a_den - p
        dme = dt * (Fe + De * dp)
        dmi = dt * (Fi + Di * dp)
        out_lim = -0.5 * m
        if dme < out_lim:
            dme = out_lim
        if dmi < out_lim:
            dmi = out_lim
        # book the flows: energy with the source temperature of the actual direction
        if dme < 0.0 or dmi < 0.0:
            xb, xo = mb / m, mo / m
        he = hi = 0.0
        if kd & 1:
            if dme >= 0.0:
                he = gtem * dme
                mb += dme
                mo += dme * x_o2_em
            else:
                he = g * T * dme
                if kd == 1:  # exhaust only: outflow scales the composition
                    f = 1.0 + dme / m
                    mb *= f
                    mo *= f
                else:
                    mb += dme * xb
                    mo += dme * xo
        if kd & 2:
            if dmi >= 0.0:
                if bm > 0.0:  # the port buffer re-enters first
                    take = dmi if dmi < bm else bm
                    f = take / bm
                    hb, bbt, bot = bE * f, bb * f, bo * f
                    bm -= take
                    bE -= hb
                    bb -= bbt
                    bo -= bot
                    fresh = dmi - take
                    hi = g * (hb + t_im * fresh)
                    mb += bbt
                    mo += bot + fresh * x_o2_im
                else:
                    hi = g * (t_im * dmi)
                    mo += dmi * x_o2_im
            else:
                hi = g * T * dmi
                bm -= dmi
                bE -= T * dmi
                bb -= dmi * xb
                bo -= dmi * xo
                mb += dmi * xb
                mo += dmi * xo
        E += qc + he + hi
        m += dme + dmi
        m_in += dmi
        m_ex += dme
        h_in += hi
        h_ex += he
    return (R * E / v_ivc, E / m, m, mb / m, mo / m, q_wall, m0, u0, cv * E, m_in, m_ex, cv * h_in,
            cv * h_ex, cv * work, bm)


@_jit
def branch_pressure(phase, w, tau, k, m_bd, p_em):
    """Exhaust pressure at the valve per step (see ``GasExchangeModel.branch_pressure``).

    ``phase`` (mates, n): CAD after each mate's EVO at the step mid-points; ``w`` pulse width (CAD), ``tau``
    emptying time constant (CAD), ``k`` = R T_em / V_b x runner gain, ``m_bd`` (mates,) blowdown masses (kg).
    """
    T = 720.0
    aw = math.exp(-w / tau)
    tw = tau / w
    y0 = tw * (1.0 - aw) * math.exp(-(T - w) / tau) / (1.0 - math.exp(-T / tau))
    yw = tw * (1.0 - aw) + y0 * aw
    # per mate j: m_j (E_j (y0 - tw) + tw) inside the pulse, m_j E_j yw / aw after, E = exp(-phase / tau)
    a, b, cc = k * (y0 - tw), k * (yw / aw), k * tw
    nm, n = phase.shape
    base = p_em - k * m_bd.sum() * tau / T
    p_min = 0.3 * p_em
    ninv = -1.0 / tau
    out = np.empty(n)
    for j in range(n):
        s = 0.0
        for i in range(nm):
            ph = phase[i, j]
            e = math.exp(ph * ninv)
            if ph < w:
                s += m_bd[i] * a * e + m_bd[i] * cc
            else:
                s += m_bd[i] * b * e
        s += base
        out[j] = s if s > p_min else p_min
    return out
