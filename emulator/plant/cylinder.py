"""Crank-angle resolved single-zone cylinder model, IVC -> EVO, vectorised over the crank-angle grid.

First law with piecewise-constant gamma(T) per grid step, solved exactly as the linear recurrence
p[i+1] = (V_i/V_{i+1})^g p_i + (g-1) V_m^(g-1) dQ_i / V_{i+1}^g (from d(p V^g) = (g-1) V^(g-1) dQ);
Woschni wall heat loss from a preceding pass; knock-integral ignition delay on the dynamic p, T from SOI;
double-Wiebe heat release.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import Combustion, Geometry

R_GAS = 287.0  # J/(kg K), charge gas constant


@dataclass(frozen=True)
class CycleOut:
    """Result of one cylinder cycle (angles in CAD aTDC, pressures in bar)."""

    soc_cad: float | None
    ca10_cad: float | None
    ca50_cad: float | None
    ca90_cad: float | None
    imep_bar: float
    p_max_bar: float


class CylinderModel:
    """Geometry and grid shared by all cylinders.

    Parameters
    ----------
    geo : Geometry
        Engine geometry.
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
        self.th, self.V, self.vd, self.dth = th, V, vd, float(th[1] - th[0])
        self.area = 2.0 * ap + math.pi * geo.bore_m * x + math.pi * geo.bore_m * vc / ap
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

    def _factors(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = np.exp(-g * self.dlnV)
        b = (g - 1.0) * np.exp((g - 1.0) * np.log(self.Vm) - g * self.lnV[1:])
        C = np.concatenate(([1.0], np.cumprod(a)))
        return C, np.concatenate(([0.0], b / C[1:]))

    # ---- first law ----
    @staticmethod
    def _recur(p0: float, rec: tuple[np.ndarray, np.ndarray], dq: np.ndarray) -> np.ndarray:
        """Solve p[i+1] = a_i p_i + b_i dq_i for a heat input dq_i (J) per grid step (closed form)."""
        C, B = rec
        q = np.empty(C.size)
        q[0] = 0.0
        q[1:] = dq
        return C * (p0 + np.cumsum(B * q))

    def _wall_loss(
        self, p: np.ndarray, T: np.ndarray, n_rpm: float, dp_comb: np.ndarray | None
    ) -> np.ndarray:
        """Woschni heat loss per grid step, J (positive = loss)."""
        w = self.c.woschni_c1 * self.sp_coef * n_rpm
        if dp_comb is None:
            h = self._woschni_k * w**0.8 * np.exp(0.8 * np.log(p * 1e-3) - 0.55 * np.log(T))
        else:
            h = self._woschni_k * np.exp(0.8 * np.log(p * 1e-3 * (w + dp_comb)) - 0.55 * np.log(T))
        qdot = h * self.area * (T - self.c.T_wall_K)
        qm = 0.5 * (qdot[1:] + qdot[:-1])
        return qm * (self.dth / (6.0 * n_rpm))

    # ---- heat release ----
    def _wiebe(self, th: np.ndarray, soc: float, fp: float, dp_: float, dd: float) -> np.ndarray:
        c = self.c
        x = np.maximum(th - soc, 0.0)
        return fp * (1.0 - np.exp(-c.wiebe_a * (x / dp_) ** (c.premix_m + 1.0))) + (1.0 - fp) * (
            1.0 - np.exp(-c.wiebe_a * (x / dd) ** (c.diff_m + 1.0))
        )

    def _cross(self, xb: np.ndarray, level: float, soc: float, fp: float, dp_: float, dd: float) -> float:
        """Angle where the burned fraction crosses ``level``: grid bracket, then secant refinement."""
        i = int(np.searchsorted(xb, level))
        i = min(max(i, 1), xb.size - 1)
        t0, t1, f0, f1 = self.th[i - 1], self.th[i], xb[i - 1] - level, xb[i] - level
        t = t0 - f0 * (t1 - t0) / (f1 - f0) if f1 != f0 else t1
        a, mp, md = self.c.wiebe_a, self.c.premix_m + 1.0, self.c.diff_m + 1.0
        for _ in range(3):  # secant on the analytic double Wiebe: removes grid interpolation error
            x = max(t - soc, 0.0)
            ft = 1.0 - fp * math.exp(-a * (x / dp_) ** mp) - (1.0 - fp) * math.exp(-a * (x / dd) ** md)
            ft -= level
            if abs(ft) < 1e-12:
                break
            if ft > 0.0:
                t1, f1 = t, ft
            else:
                t0, f0 = t, ft
            t = t0 - f0 * (t1 - t0) / (f1 - f0) if f1 != f0 else t
        return float(t)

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
        """
        c = self.c
        V = self.V
        mR = p_ivc_pa * V[0] / t_ivc_k
        # pass 1: adiabatic polytrope -> Woschni loss estimate; pass 2: motored with that loss
        T = t_ivc_k * self._shape_T
        p = T * mR / V
        qw_m = self._wall_loss(p, T, n_rpm, None)
        p_mot = self._recur(p_ivc_pa, self._rec_m, -qw_m)
        T_mot = p_mot * V / mR
        if m_fuel_kg <= 0.0:
            return CycleOut(None, None, None, None, self._imep(p_mot), float(p_mot.max()) * 1e-5)
        # ignition delay: knock integral of 1/tau over the dynamic (pre-SOC) trace from SOI
        tau_ms = (
            c.tau_A_ms
            * phi**-c.tau_phi_exp
            * (x_o2 / 0.232) ** -c.tau_o2_exp
            * (p_mot * 1e-5) ** -c.tau_p_exp
            * np.exp(c.tau_Ea_K / T_mot)
        )
        rate = (1000.0 / (6.0 * n_rpm)) / tau_ms  # 1/CAD
        integ = np.empty(rate.size)
        integ[0] = 0.0
        integ[1:] = np.cumsum(0.5 * (rate[1:] + rate[:-1]) * self.dth)
        i_soi = float(np.interp(soi_cad, self.th, integ))
        j = int(np.searchsorted(integ, i_soi + 1.0))
        if j >= integ.size:  # no ignition before EVO: misfire
            return CycleOut(None, None, None, None, self._imep(p_mot), float(p_mot.max()) * 1e-5)
        soc = float(self.th[j - 1] + (i_soi + 1.0 - integ[j - 1]) / (integ[j] - integ[j - 1]) * self.dth)
        soc = max(soc, soi_cad)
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
        xb = self._wiebe(self.th, soc, fp, dpre, ddif)
        q_tot = c.comb_eff * m_fuel_kg * c.lhv_J_per_kg
        dq = np.diff(xb) * q_tot
        # pass 3: fired with the motored loss, pass 4: fired with Woschni incl. the combustion term
        p_f = self._recur(p_ivc_pa, self._rec_f, dq - qw_m)
        T_f = p_f * V / mR
        vr = self.vd * t_ivc_k / (p_ivc_pa * V[0])
        dp_c = c.woschni_c2 * vr * np.maximum(p_f - p_mot, 0.0)
        qw_f = self._wall_loss(p_f, T_f, n_rpm, dp_c)
        p_f = self._recur(p_ivc_pa, self._rec_f, dq - qw_f)
        if not math.isfinite(float(p_f[-1])):
            raise ArithmeticError("cylinder pressure became non-finite")
        ca10 = self._cross(xb, 0.1, soc, fp, dpre, ddif)
        ca50 = self._cross(xb, 0.5, soc, fp, dpre, ddif)
        ca90 = self._cross(xb, 0.9, soc, fp, dpre, ddif)
        return CycleOut(soc, ca10, ca50, ca90, self._imep(p_f), float(p_f.max()) * 1e-5)

    def _imep(self, p: np.ndarray) -> float:
        """Gross indicated mean effective pressure IVC..EVO, bar."""
        return float(np.dot(0.5 * (p[1:] + p[:-1]), self.dV)) / self.vd * 1e-5
