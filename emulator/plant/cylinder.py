"""Crank-angle resolved single-zone cylinder model, IVC -> EVO, vectorised over the crank-angle grid.

First law with piecewise-constant gamma(T) per grid step, solved exactly as the linear recurrence
p[i+1] = (V_i/V_{i+1})^g p_i + (g-1) V_m^(g-1) dQ_i / V_{i+1}^g (from d(p V^g) = (g-1) V^(g-1) dQ),
i.e. p = C (p_ivc + cumsum(B dQ)) with C, B precomputed per gamma profile;
Woschni wall heat loss from a preceding pass; knock-integral ignition delay on the dynamic p, T from SOI;
double-Wiebe heat release.

Evaluation (same physics and discretisation as the original four-pass implementation, reorganised so that
a fired cycle costs ~40 numpy calls on <= 2n points plus short scalar loops; SOC, IMEP and p_max agree with it
to round-off, CA10/50/90 to < 1e-4 CAD, now converged to ~1e-8 CAD instead of ~4e-5 CAD):

* Pass 1+2 (motored with the Woschni loss of the adiabatic polytrope) are linear in three precomputed traces:
  the loss is ``a_s (T_ivc Q1 - T_wall Q0)`` with grid shapes Q1, Q0 and one scalar ``a_s(p_ivc, T_ivc, N)``,
  so ``p_mot = p_ivc M0 + a_s T_ivc M1 + a_s T_wall M2`` exactly (likewise pass 3's fired-gamma base trace).
* Ignition delay: the knock integral (trapezoidal on the grid, from the cell holding SOI) is a scalar loop
  over the few cells SOI..SOC (vectorised only past ``_KNOCK_WINDOW_CAD``, e.g. towards a misfire).
* The double Wiebe and its heat release are evaluated from SOC on only (the premixed term only while it is
  above round-off); pressures are carried scaled by ``1/(m R)`` so that ``T = P V`` needs no extra pass.
* Pass 4 Woschni is factorised as ``K' P^0.25 (P V^0.45 A - T_wall V^-0.55 A) z^0.8`` with
  ``z = 1 + C2 V_d max(P3 - P_mot, 0) / w`` (1 before SOC/gamma switch); one (7, 2n) matrix product
  yields both P3 and 1 - g P_mot.
* CA10/50/90: linear interpolation of the cumulative heat release on the grid as the start, then Newton
  steps on the analytic double Wiebe (grid independent, so CA50(SOI) has no grid jitter).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import NamedTuple

import numpy as np

from .config import Combustion, Geometry

R_GAS = 287.0  # J/(kg K), charge gas constant
_KNOCK_WINDOW_CAD = 24.0  # first knock-integral window after SOI, CAD (extended to EVO if needed)
_EXP_CUT = 40.0  # exp(-40) = 4e-18: premixed Wiebe term below round-off of the unburned fraction
_LEVELS_L = (0.1, 0.5, 0.9)  # burned-fraction crossings reported (CA10, CA50, CA90)
_NEWTON = (2, 2, 1)  # Newton steps on the analytic Wiebe after the grid interpolation, per crossing


class CycleOut(NamedTuple):
    """Result of one cylinder cycle (angles in CAD aTDC, pressures in bar); immutable."""

    soc_cad: float | None
    ca10_cad: float | None
    ca50_cad: float | None
    ca90_cad: float | None
    imep_bar: float
    p_max_bar: float


class CylinderModel:
    """Geometry, grid and all precomputed first-law / Woschni factors shared by all cylinders.

    Parameters
    ----------
    geo : Geometry
        Engine geometry (m, CAD aTDC).
    comb : Combustion
        Combustion constants.
    """

    def __init__(self, geo: Geometry, comb: Combustion) -> None:
        self.geo, self.c = geo, comb
        n = int(round((geo.evo_cad - geo.ivc_cad) / comb.grid_cad)) + 1
        th = np.linspace(geo.ivc_cad, geo.evo_cad, n)
        a = geo.stroke_m / 2.0
        l_ = geo.conrod_m
        ap = math.pi * geo.bore_m**2 / 4.0
        vd = ap * geo.stroke_m
        vc = vd / (geo.compression_ratio - 1.0)
        r = np.radians(th)
        x = l_ + a - a * np.cos(r) - np.sqrt(l_**2 - (a * np.sin(r)) ** 2)
        V = vc + ap * x
        self.n = n
        self.th, self.V, self.vd, self.dth = th, V, vd, float(th[1] - th[0])
        self.th0 = float(th[0])
        self.area = 2.0 * ap + math.pi * geo.bore_m * x + math.pi * geo.bore_m * vc / ap  # m^2
        self.lnV = np.log(V)
        self.dlnV = np.diff(self.lnV)  # ln(V_{i+1}/V_i)
        self.Vm = 0.5 * (V[1:] + V[:-1])
        self.dV = np.diff(V)
        self.sp_coef = 2.0 * geo.stroke_m / 60.0  # mean piston speed per rpm, m/s
        self._woschni_k = 3.26 * geo.bore_m**-0.2

        # piecewise-constant gamma profiles, precomputed recurrence factors (see module docstring)
        g_m = np.full(self.dlnV.size, comb.gamma_motored)
        g_f = np.where(th[:-1] < comb.gamma_switch_cad, comb.gamma_motored, comb.gamma_burned)
        self._rec_m = self._factors(g_m)
        self._rec_f = self._factors(g_f)
        self._shape_T = np.exp(-(comb.gamma_motored - 1.0) * (self.lnV - self.lnV[0]))
        differ = np.nonzero(g_f != g_m)[0]
        self._i_gamma = int(differ[0]) + 1 if differ.size else n  # first point where the fired gamma acts

        # motored loss of the adiabatic polytrope: qw_i = a_s (T_ivc Q1_i - T_wall Q0_i), a_s see cycle()
        shape_p = self._shape_T * V[0] / V  # p / p_ivc on the polytrope
        g_shape = np.exp(0.8 * np.log(shape_p) - 0.55 * np.log(self._shape_T)) * self.area
        q1 = 0.5 * (g_shape[1:] * self._shape_T[1:] + g_shape[:-1] * self._shape_T[:-1])
        q0 = 0.5 * (g_shape[1:] + g_shape[:-1])
        self._M_m = self._basis(self._rec_m, q1, q0)  # p_mot = (p_ivc, a_s T_ivc, a_s T_wall) @ M_m
        self._M_f = self._basis(self._rec_f, q1, q0)  # fired gamma, motored loss, no heat release
        # IMEP weights: int p dV with the trapezoid rule = p @ w_imep
        w = np.zeros(n)
        w[:-1] += 0.5 * self.dV
        w[1:] += 0.5 * self.dV
        self._w_imep = w / vd * 1e-5  # bar per Pa
        self._imep_m = self._M_m @ self._w_imep  # motored IMEP per basis coefficient
        # fired Woschni factors (T = p V / (m R) substituted)
        self._av1 = self.area * np.exp(0.45 * self.lnV)  # m^2 m^1.35
        self._av0_tw = comb.T_wall_K * self.area * np.exp(-0.55 * self.lnV)
        self._Bf1 = self._rec_f[1][1:]  # B for step i (heat of step i enters point i+1)
        self._Cf = self._rec_f[0]
        self._Cf1 = self._Cf[1:].copy()
        self._w_imep0, self._w_imep1 = float(self._w_imep[0]), self._w_imep[1:].copy()
        self._knock_steps = max(2, int(math.ceil(_KNOCK_WINDOW_CAD / self.dth)))
        self._V0 = float(V[0])
        self._invV = 1.0 / V
        self._th_l = th.tolist()
        self._invV_l = self._invV.tolist()
        self._m0_l, self._m1_l, self._m2_l = (row.tolist() for row in self._M_m)
        self._levels = np.array(_LEVELS_L)
        self._mp, self._md = comb.premix_m + 1.0, comb.diff_m + 1.0
        self._mp_int = int(self._mp) if self._mp == int(self._mp) and 2 <= self._mp <= 4 else 0
        self._a_mp = comb.wiebe_a ** (1.0 / self._mp)  # a (x/d)^m = (a^(1/m) x / d)^m
        self._a_md = comb.wiebe_a ** (1.0 / self._md)
        self._x_cut_mp = (_EXP_CUT / comb.wiebe_a) ** (1.0 / self._mp)  # (x/dp) beyond which e1 < e^-40
        # (7, 2n): [[M_f, 0], [0, M_m], [0, 1]] so that one product gives P3 and 1 - g P_mot, see cycle()
        self._M7 = np.zeros((7, 2 * n))
        self._M7[:3, :n] = self._M_f
        self._M7[3:6, n:] = self._M_m
        self._M7[6, n:] = 1.0

    def _factors(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Recurrence factors C (n,) and B (n,) for a gamma profile per step ``g`` (n-1,)."""
        a = np.exp(-g * self.dlnV)
        b = (g - 1.0) * np.exp((g - 1.0) * np.log(self.Vm) - g * self.lnV[1:])
        C = np.concatenate(([1.0], np.cumprod(a)))
        return C, np.concatenate(([0.0], b / C[1:]))

    @staticmethod
    def _basis(rec: tuple[np.ndarray, np.ndarray], q1: np.ndarray, q0: np.ndarray) -> np.ndarray:
        """Traces (3, n) so that ``(p_ivc, c1, c2) @ M`` solves the recurrence for dq = -(c1 q1 - c2 q0)."""
        C, B = rec
        s1 = np.concatenate(([0.0], np.cumsum(B[1:] * q1)))
        s0 = np.concatenate(([0.0], np.cumsum(B[1:] * q0)))
        return np.ascontiguousarray(np.stack([C, -C * s1, C * s0]))

    def cycle(
        self,
        p_ivc_pa: float,
        t_ivc_k: float,
        n_rpm: float,
        phi: float,
        x_o2: float,
        x_dil: float,
        soi_cad: float,
        m_fuel_kg: float,
    ) -> CycleOut:
        """Simulate one cycle.

        Parameters
        ----------
        p_ivc_pa, t_ivc_k : float
            Charge state at IVC, Pa and K.
        n_rpm : float
            Engine speed, rpm.
        phi : float
            In-cylinder equivalence ratio (oxygen based), -.
        x_o2 : float
            In-cylinder O2 mass fraction (charge incl. residual), -.
        x_dil : float
            Burned-gas dilution EGR + x_r, -.
        soi_cad : float
            Start of injection, CAD aTDC.
        m_fuel_kg : float
            Injected fuel, kg (0 for a motored cycle).

        Returns
        -------
        CycleOut
            SOC/CA10/CA50/CA90 in CAD aTDC (None if not fired), IMEP and peak pressure in bar.
        """
        c = self.c
        n, dth = self.n, self.dth
        s_mr = t_ivc_k / (p_ivc_pa * self._V0)  # 1 / (m R), K/(Pa m^3); p s_mr = T / V
        w = c.woschni_c1 * self.sp_coef * n_rpm  # Woschni gas velocity (motored part), m/s
        a_s = self._woschni_k * (w * p_ivc_pa * 1e-3) ** 0.8 * t_ivc_k**-0.55 * (dth / (6.0 * n_rpm))
        c0, c1, c2 = p_ivc_pa, a_s * t_ivc_k, a_s * c.T_wall_K  # motored trace = c0 M0 + c1 M1 + c2 M2
        if m_fuel_kg <= 0.0:
            return self._motored(c0, c1, c2)
        # ignition delay: knock integral of 1/tau over the dynamic motored-with-loss trace from SOI
        k_scale = (
            (1000.0 / (6.0 * n_rpm))
            / c.tau_A_ms
            * phi**c.tau_phi_exp
            * (x_o2 / 0.232) ** c.tau_o2_exp
            * 1e-5**c.tau_p_exp
        )  # 1/tau = k_scale p[Pa]^tau_p exp(-Ea/T), 1/CAD
        i0 = min(max(int((soi_cad - self.th0) / dth), 0), n - 2)
        hit = self._knock(i0, soi_cad, c0, c1, c2, k_scale * 0.5 * dth, c.tau_Ea_K / s_mr)
        if hit is None:  # no ignition before EVO: misfire
            return self._motored(c0, c1, c2)
        soc = max(hit, soi_cad)
        # double Wiebe: premixed fraction grows with the delay; durations with dilution, phi, speed, boost
        delay = soc - soi_cad
        fp = min(c.premix_frac_max, c.premix_frac_delay_gain * delay)
        mult = (
            (1.0 + x_dil) ** c.dur_dilution_exp
            * (phi / 0.7) ** c.dur_phi_exp
            * (n_rpm / 1200.0) ** c.dur_speed_exp
            * (p_ivc_pa / 2e5) ** c.dur_boost_exp
        )
        dpre, ddif = c.premix_dur_cad * mult, c.diff_dur_cad * mult
        mp, md = self._mp, self._md
        k = min(bisect_right(self._th_l, soc), n - 1)  # first grid point with burned fraction > 0
        x = self.th[k:] - soc
        if k == n - 1:  # SOC at the last grid point (only reachable through the clamp above)
            x = np.maximum(x, 0.0)
        # unburned fraction y = fp exp(-a (x/dp)^mp) + (1 - fp) exp(-a (x/dd)^md) at points k-1 .. n-1;
        # the premixed term is only evaluated while a (x/dp)^mp < _EXP_CUT (beyond, it is below round-off)
        # (scaled by the heat release q_s, so that its differences are the heat per step directly)
        q_s = c.comb_eff * m_fuel_kg * c.lhv_J_per_kg * s_mr
        y = np.empty(n - k + 1)
        y[0] = q_s
        yw = y[1:]
        np.exp(np.subtract(math.log(q_s * (1.0 - fp)), np.power(x * (self._a_md / ddif), md)), out=yw)
        if fp > 0.0:
            m1 = min(x.size, bisect_right(self._th_l, soc + dpre * self._x_cut_mp) - k)
            xs = x[:m1] * (self._a_mp / dpre)
            if self._mp_int:  # integer exponent (premix_m = 2 -> 3): repeated product, cheaper than pow
                r = xs * xs
                for _ in range(self._mp_int - 2):
                    r *= xs
            else:
                r = np.power(xs, mp)
            yw[:m1] += np.exp(np.subtract(math.log(q_s * fp), r))
        # everything below in scaled pressure P = p s_mr (= T/V), so T = P V needs no extra pass
        bdq = y[:-1] - yw
        bdq *= self._Bf1[k - 1 :]  # B dQ of steps k-1 .. n-2
        cp = np.add.accumulate(bdq)
        cp *= self._Cf[k:]  # pressure rise from the heat release, points k .. n-1
        # pass 3: fired gamma, motored loss (precomputed basis) + heat release from SOC
        # one matrix product gives P3 (rows 0..n-1) and 1 - g P_mot (rows n..2n-1), g = C2 vd / w
        g = c.woschni_c2 * self.vd / w
        gs = g * s_mr
        coef = np.array((c0 * s_mr, c1 * s_mr, c2 * s_mr, -gs * c0, -gs * c1, -gs * c2, 1.0))
        both = np.dot(coef, self._M7)
        p3 = both[:n]
        p3[k:] += cp
        # pass 4: fired with Woschni incl. the combustion term C2 vd T_ivc/(p_ivc V_ivc) (p - p_mot):
        # h ~ (w + dp_c)^0.8 = w^0.8 z^0.8 with z = 1 + g max(P3 - P_mot, 0), only from where P3 can differ
        u = np.sqrt(np.sqrt(p3))
        u *= p3 * self._av1 - self._av0_tw
        wl = min(k, self._i_gamma)
        z = p3[wl:] * g
        z += both[n + wl :]
        np.maximum(z, 1.0, out=z)
        np.power(z, 0.8, out=z)
        u[wl:] *= z
        loss = -(self._woschni_k * (1e-3 * w) ** 0.8 * s_mr**0.2 * 0.5 * dth / (6.0 * n_rpm))
        step = u[1:] + u[:-1]
        step *= self._Bf1
        step *= loss
        step[k - 1 :] += bdq
        p0 = p_ivc_pa * s_mr
        step[0] += p0
        acc = np.add.accumulate(step)  # P / C at points 1 .. n-1 (point 0 is the IVC state p0)
        acc *= self._Cf1
        p_max = acc.item(acc.argmax()) / s_mr
        if not math.isfinite(p_max):
            raise ArithmeticError("cylinder pressure became non-finite")
        imep = (float(np.dot(acc, self._w_imep1)) + p0 * self._w_imep0) / s_mr
        # CA10/50/90: linear interpolation of the cumulative heat release in its grid bracket, then
        # Newton steps (_NEWTON) on the analytic double Wiebe (removes the grid interpolation error)
        xb = np.subtract(q_s, y)  # burned fraction x q_s at points k-1 .. n-1, ascending
        brk = xb.searchsorted(self._levels * q_s).tolist()
        th_l, top = self._th_l, xb.size - 1
        guess = []
        for m, j in enumerate(brk):
            j = min(max(j, 1), top)
            f0, f1 = xb.item(j - 1), xb.item(j)
            t0 = th_l[k - 2 + j]
            guess.append(t0 + (_LEVELS_L[m] * q_s - f0) / (f1 - f0) * dth if f1 != f0 else t0 + dth)
        a_w, exp = c.wiebe_a, math.exp
        cas = [0.0, 0.0, 0.0]
        for m, t in enumerate(guess):
            lev = _LEVELS_L[m]
            for _ in range(_NEWTON[m]):
                xx = t - soc
                if xx <= 0.0:
                    break
                r1 = (xx / dpre) ** mp
                r2 = (xx / ddif) ** md
                e1 = fp * exp(-a_w * r1)
                e2 = (1.0 - fp) * exp(-a_w * r2)
                den = a_w * (mp * r1 * e1 + md * r2 * e2)  # d(burned fraction)/dt * xx
                if den <= 0.0:
                    break
                t -= (1.0 - lev - e1 - e2) * xx / den
            cas[m] = t
        return CycleOut(soc, cas[0], cas[1], cas[2], imep, p_max * 1e-5)

    def _knock(
        self, i0: int, soi_cad: float, c0: float, c1: float, c2: float, h: float, ea_mr: float
    ) -> float | None:
        """SOC (CAD aTDC) from the knock integral of 1/tau, trapezoidal on the grid, from the SOI cell.

        The motored-with-loss pressure at point i is ``c0 M0_i + c1 M1_i + c2 M2_i`` (Pa) and
        ``1/tau = k p^tau_p exp(-ea_mr / (p V))`` with ``h = k dth / 2``. The integral at SOI is interpolated
        linearly in its cell; SOC is where it has grown by one, interpolated linearly in its cell.
        Typical delays take a few cells, so a scalar loop is used for the first ``_knock_steps`` cells
        and a vectorised pass for the rest. Returns None if the charge does not ignite before EVO.
        """
        n, dth, tp = self.n, self.dth, self.c.tau_p_exp
        m0, m1, m2, iv = self._m0_l, self._m1_l, self._m2_l, self._invV_l
        exp, log = math.exp, math.log
        p = c0 * m0[i0] + c1 * m1[i0] + c2 * m2[i0]
        r0 = exp(tp * log(p) - ea_mr * iv[i0] / p)
        p = c0 * m0[i0 + 1] + c1 * m1[i0 + 1] + c2 * m2[i0 + 1]
        r1 = exp(tp * log(p) - ea_mr * iv[i0 + 1] / p)
        acc = (r0 + r1) * h  # integral over the SOI cell
        target = (soi_cad - self._th_l[i0]) / dth * acc + 1.0
        prev = 0.0
        i = i0 + 1  # acc = integral from point i0 to point i
        i_stop = min(n - 1, i0 + self._knock_steps)
        while acc < target and i < i_stop:
            i += 1
            p = c0 * m0[i] + c1 * m1[i] + c2 * m2[i]
            r0, r1 = r1, exp(tp * log(p) - ea_mr * iv[i] / p)
            prev, acc = acc, acc + (r0 + r1) * h
        if acc < target:
            if i >= n - 1:
                return None
            M = self._M_m[:, i:]
            pv = c0 * M[0] + c1 * M[1] + c2 * M[2]
            r = np.exp(tp * np.log(pv) - ea_mr * self._invV[i:] / pv)
            integ = acc + np.add.accumulate((r[1:] + r[:-1]) * h)
            jr = int(integ.searchsorted(target))
            if jr >= integ.size:
                return None
            prev = float(integ[jr - 1]) if jr > 0 else acc
            acc = float(integ[jr])
            i += jr + 1
        return self._th_l[i - 1] + (target - prev) / (acc - prev) * dth

    def _motored(self, c0: float, c1: float, c2: float) -> CycleOut:
        """Motored (or misfired) cycle from the basis coefficients c0 = p_ivc (Pa), c1, c2 (module doc)."""
        M = self._M_m
        p_mot = c0 * M[0] + c1 * M[1] + c2 * M[2]
        p_max = p_mot.item(p_mot.argmax())
        imep = c0 * self._imep_m[0] + c1 * self._imep_m[1] + c2 * self._imep_m[2]
        return CycleOut(None, None, None, None, float(imep), p_max * 1e-5)
