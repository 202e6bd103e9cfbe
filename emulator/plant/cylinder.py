"""Crank-angle resolved single-zone cylinder model, IVC -> EVO, vectorised over the crank-angle grid.

First law with piecewise-constant gamma(T) per grid step, solved exactly as the linear recurrence
p[i+1] = (V_i/V_{i+1})^g p_i + (g-1) V_m^(g-1) dQ_i / V_{i+1}^g (from d(p V^g) = (g-1) V^(g-1) dQ),
i.e. p = C (p_ivc + cumsum(B dQ)) with C, B precomputed per gamma profile; Woschni wall heat loss (lumped
wall temperature per call); knock-integral ignition delay on the dynamic p, T from SOI; heat release from the
injection-rate profile and a mixing-controlled (Chmela-Orthaber) burn with a premixed part (see README).

Evaluation:

* Pass 1+2 (motored with the Woschni loss of the adiabatic polytrope) are linear in three precomputed traces:
  the loss is ``a_s (T_ivc Q1 - T_wall Q0)`` with grid shapes Q1, Q0 and one scalar ``a_s(p_ivc, T_ivc, N)``,
  so ``p_mot = p_ivc M0 + a_s T_ivc M1 + a_s T_wall M2`` exactly (likewise pass 3's fired-gamma base trace).
* Ignition delay: the knock integral (trapezoidal on the grid, from the cell holding SOI) is a scalar loop
  over the few cells SOI..SOC (vectorised only past a window, e.g. towards a misfire; ``ignition.py``).
* Heat release on a burn grid that starts at the actual SOI (so it is smooth in SOI): top-hat injection rate
  from the nozzle flow (rail-pressure map), injection turbulence k (Chmela-Orthaber source/decay, closed
  form), mixing rate a = C_mod (x_O2/x_ref) (p_IVC/p_ref)^e exp(C_rate sqrt(k)/V^(1/3)). Premixed pool
  P = M(SOC) with dM/dt = b a (F - M) from SOI (b <= 1: fuel prepared during the delay), burned by a Wiebe
  from SOC; diffusion dQd/dt = a (F - P - Qd) from SOC (Chmela-Orthaber on the fuel not in the pool). Both
  linear ODEs are integrated exactly for a piecewise-constant rate per step. For b <= 1,
  dQ(t)/dSOC = a (F - P) [b (W - 1) + (b - 1) e^-A] - P W' <= 0: CA50 is later for any later SOC.
  CA10/50/90 by cubic Hermite interpolation (dQ/dt known exactly at the nodes; ``burn_angles.py``).
* Pass 4 Woschni is factorised as ``K' P^0.25 (P V^0.45 A - T_wall V^-0.55 A) z^0.8`` with
  ``z = 1 + C2 V_d max(P3 - P_mot, 0) / w`` (1 before SOC/gamma switch); one (7, 2n) matrix product
  yields both P3 and 1 - g P_mot.
* The elementwise passes, running sums and scalar loops between numpy's array exp / power, the wall heat's
  pairwise sum and the two dot products are compiled (``_cycle_kernels.py``: the same operations in the
  same order, so bit-identical to the numpy / Python passes they replace; ``burn_angles.py`` likewise).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import NamedTuple

import numpy as np

from . import _cycle_kernels as ck
from .burn_angles import burn_angles
from .config import Combustion, Geometry, Injection
from .cylinder_buffers import WorkBuffers
from .ignition import KnockIntegral


class CycleOut(NamedTuple):
    """Result of one cylinder cycle (angles in CAD aTDC, pressures in bar); immutable."""

    soc_cad: float | None
    ca10_cad: float | None
    ca50_cad: float | None
    ca90_cad: float | None
    imep_bar: float
    p_max_bar: float
    p_evo_pa: float  #: cylinder pressure at EVO, Pa
    t_evo_k: float  #: cylinder temperature at EVO, K
    q_wall_j: float  #: wall heat loss IVC..EVO, J (> 0: gas loses heat)
    x_burn: float  #: fraction of the fuel burned by EVO, -
    premix_frac: float  #: fuel prepared before SOC (premixed part) as a fraction of the fuel, 0 if not fired
    #: internal energy change IVC..EVO, J: m int c_v dT with the cycle's piecewise-constant gamma (R/(g-1))
    du_j: float


class CylinderModel(WorkBuffers):
    """Geometry, grid and all precomputed first-law / Woschni factors shared by all cylinders.

    :meth:`cycle` caches what depends only on the speed or only on the SOI value (bounded) and writes into
    work buffers kept per burn-node count and for the pressure grid; it returns only floats, so a result
    never depends on earlier calls, but one model must not run two cycles at once (threads).

    Parameters
    ----------
    geo : Geometry
        Engine geometry (m, CAD aTDC).
    comb : Combustion
        Combustion constants.
    inj : Injection
        Injector (nozzle) constants.
    """

    def __init__(self, geo: Geometry, comb: Combustion, inj: Injection) -> None:
        self.geo, self.c, self.inj = geo, comb, inj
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
        self._V_sw = float(V[self._i_gamma - 1])  # volume where the gamma switches (EVO if it never does)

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
        self._av0 = self.area * np.exp(-0.55 * self.lnV)
        self._q1sum, self._q0sum = float(q1.sum()), float(q0.sum())  # motored wall heat = c1 q1sum - c2 q0sum
        self._Bf1 = self._rec_f[1][1:]  # B for step i (heat of step i enters point i+1)
        self._Cf = self._rec_f[0]
        self._Cf1 = self._Cf[1:].copy()
        self._w_imep0, self._w_imep1 = float(self._w_imep[0]), self._w_imep[1:].copy()
        self._V0 = float(V[0])
        self._invV = 1.0 / V
        self._th_l = th.tolist()
        self._m0_l, self._m1_l, self._m2_l = (row.tolist() for row in self._M_m)
        self._ignition = KnockIntegral(th, self._invV, self._M_m, self.dth, comb.tau_p_exp)
        # burn grid (starts at SOI): V^(-1/3) table at 0.125 CAD for interpolation
        self._hb = comb.burn_grid_cad
        vstep = self._hb / 8.0  # 8 table points per burn step (0.125 CAD)
        self._vt_th = np.arange(geo.ivc_cad - 1.0, geo.evo_cad + 2.0 * comb.burn_grid_cad + 1.0, vstep)
        r_t = np.radians(self._vt_th)  # exact V on the table
        v_t = vc + ap * (l_ + a - a * np.cos(r_t) - np.sqrt(l_**2 - (a * np.sin(r_t)) ** 2))
        self._vt = v_t ** (-1.0 / 3.0)
        self._dvt = np.diff(self._vt)
        self._vt_th0, self._vt_inv, self._vt_th_l = float(self._vt_th[0]), 1.0 / vstep, self._vt_th.tolist()
        self._tau_b = np.arange(int((geo.evo_cad - geo.ivc_cad) / self._hb) + 3) * self._hb
        self._a_nozzle = inj.n_holes * math.pi / 4.0 * inj.hole_diameter_m**2
        self._jb = np.arange(self._tau_b.size, dtype=float)  # burn-node index (steps after SOI)
        self._w_m1 = comb.premix_wiebe_m + 1.0
        # premixed Wiebe in burn steps: a_w (x / d)^(m+1) = (x w_scale)^(m+1)
        self._w_scale = 6.908 ** (1.0 / self._w_m1) * self._hb / comb.premix_dur_cad
        self._turb_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._rpm_cache: dict[float, tuple] = {}
        self._tau_l = self._tau_b.tolist()
        self._jbs = self._jb * self._w_scale
        self._evo = float(geo.evo_cad)
        self._V_end = float(V[-1])
        # (7, 2n): [[M_f, 0], [0, M_m], [0, 1]] so that one product gives P3 and 1 - g P_mot, see cycle()
        self._M7 = np.zeros((7, 2 * n))
        self._M7[:3, :n] = self._M_f
        self._M7[3:6, n:] = self._M_m
        self._M7[6, n:] = 1.0
        # per-call constants of cycle(), packed once (config values and exact products of them)
        self._cc = (comb.tau_phi_exp, comb.o2_ref, comb.tau_o2_exp, comb.tau_Ea_K, 0.5 * comb.c_turb,
                    comb.mix_air_ratio, comb.lst_o2_exp, comb.c_rate_s, comb.o2_rate_exp, comb.p_ref_pa,
                    comb.p_exp, comb.premix_prep_frac, comb.comb_eff, comb.lhv_J_per_kg, comb.woschni_z_max,
                    comb.gamma_motored - 1.0, comb.gamma_burned - 1.0)
        self._mdot_k = inj.nozzle_cd * self._a_nozzle * inj.fuel_density_kg_m3  # mdot = this x v_th
        self._soc_max = self._evo - 2.0 * self._hb  # SOC later than this: misfire
        self._soi_cache: dict[float, tuple] = {}
        self._nb_bufs: dict[int, tuple[np.ndarray, ...]] = {}  # burn-grid work buffers per node count
        self._make_work_buffers()
        ck.load()  # the compiled loops, from numba's cache: here, not in a real-time loop's first cycle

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
        soi_cad: float,
        m_fuel_kg: float,
        t_wall_k: float,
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
        soi_cad : float
            Actual start of injection, CAD aTDC.
        m_fuel_kg : float
            Injected fuel, kg (0 for a motored cycle).
        t_wall_k : float
            Wall temperature (Woschni), K.

        Returns
        -------
        CycleOut
            SOC/CA10/CA50/CA90 in CAD aTDC (None if not fired), IMEP and peak pressure in bar, EVO state.
        """
        n = self.n
        rc = self._rpm_cache.get(n_rpm)
        if rc is None:
            rc = self._rpm_consts(n_rpm)
        wa, ms_cad_s, k_rpm, cd, h1s, e1s, g, loss_k, ln_mix = rc
        s_mr = t_ivc_k / (p_ivc_pa * self._V0)  # 1 / (m R), K/(Pa m^3); p s_mr = T / V
        a_s = wa * p_ivc_pa**0.8 * t_ivc_k**-0.55
        c0, c1, c2 = p_ivc_pa, a_s * t_ivc_k, a_s * t_wall_k  # motored trace = c0 M0 + c1 M1 + c2 M2
        if m_fuel_kg <= 0.0:
            return self._motored(c0, c1, c2, s_mr)
        (tau_phi_exp, o2_ref, tau_o2_exp, tau_ea, c_turb_h, mix_air_ratio, lst_o2_exp, c_rate, o2_rate_exp,
         p_ref, p_exp, bp, comb_eff, lhv, z_max, gm1_m, gm1_b) = self._cc
        sc = self._soi_cache.get(soi_cad)
        if sc is None:
            sc = self._soi_consts(soi_cad)
        i0, fs, p0i, p1i, p2i, p0j, p1j, p2j, nb, tau, tau_th, v13, bufs = sc
        # ignition delay: knock integral of 1/tau over the dynamic motored-with-loss trace from SOI
        # 1/tau = k p^tau_p exp(-Ea/T)
        xr = x_o2 / o2_ref
        k_scale = k_rpm * phi**tau_phi_exp * xr**tau_o2_exp
        dth = self.dth
        hit = self._ignition.soc(i0, soi_cad, c0, c1, c2, k_scale * 0.5 * dth, tau_ea / s_mr)
        if hit is None or hit > self._soc_max:  # no ignition before EVO: misfire
            return self._motored(c0, c1, c2, s_mr)
        soc = soi_cad if soi_cad > hit else hit
        # injection: top-hat rate from the nozzle flow at rail minus cylinder pressure at SOI
        p_soi = (1.0 - fs) * (c0 * p0i + c1 * p1i + c2 * p2i) + fs * (c0 * p0j + c1 * p1j + c2 * p2j)
        inj = self.inj
        p_rail = inj.rail_pressure_bar * (m_fuel_kg * 1e6 / inj.rail_ref_fuel_mg) ** inj.rail_fuel_exp
        lim = inj.rail_min_bar
        p_rail = lim if lim > p_rail else p_rail
        lim = inj.rail_max_bar
        p_rail = (lim if lim < p_rail else p_rail) * 1e5
        dp = p_rail - p_soi
        v_th = math.sqrt(2.0 * (1e6 if 1e6 > dp else dp) / inj.fuel_density_kg_m3)
        mdot = self._mdot_k * v_th  # kg/s
        dur = m_fuel_kg / mdot / ms_cad_s  # injection duration, CAD
        v_inj = inj.nozzle_cd * v_th
        # burn grid from SOI: tau (CAD after SOI); fh: half the injected fraction of the fuel (the 0.5 of the
        # step averages)
        hb = self._hb
        half_per_dur = 0.5 / dur
        # injection turbulence (Chmela-Orthaber): dE/dt = 0.5 C_turb mdot v^2 - C_diss E, k = E/(m_inj(1+lL)):
        # k/k0 = g = (exp(-c max(tau - D, 0)) - exp(-c tau)) / (c min(tau, D)), g(0) = 1 (closed form), i.e.
        # sqrt(g) = sqrt((1 - e^-c tau) / (c tau)) while injecting (tau <= D),
        # e^(-c tau / 2) sqrt((e^cD - 1) / cD) after; both tables cached per decay rate c
        # stoichiometric gas/fuel ratio of the diluted charge: L_st ~ 1/x_O2 (more gas to entrain per fuel)
        k0 = c_turb_h * v_inj * v_inj / (1.0 + mix_air_ratio * (o2_ref / x_o2) ** lst_o2_exp)
        # mixing rate a = C_mod (x_O2/x_ref)^e (p_IVC/p_ref)^e2 exp(C_rate sqrt(k) / V^(1/3)), per burn step
        kr = c_rate * math.sqrt(k0)
        cdd = cd * dur
        kr_after = kr * math.sqrt(math.expm1(cdd) / cdd)
        # half rate: a[1:] + a[:-1] is the step mean
        ln_a = ln_mix + math.log(xr**o2_rate_exp * (p_ivc_pa / p_ref) ** p_exp)
        a, A, eA, fh, fm, J, Q, pe_buf = bufs  # work buffers (nb nodes; A[0] = J[0] = 0)
        ck.mixing_rate_log(a, fh, tau, h1s, e1s, v13, nb, dur, half_per_dur, kr, kr_after, ln_a)
        np.exp(a, out=a)
        # Chmela-Orthaber integrating factor, rate a piecewise constant per step: A_j = int_0^tau_j a,
        # J_j = int_0^tau_j a e^A F (exact for the step means of F)
        ck.rate_integral(a, A, nb)
        np.exp(A, out=eA)
        # premixed pool P: fuel prepared during the delay, dM/dt = b a (F - M) from SOI (b <= 1), at SOC
        # M_ks = sum_j (e^(b A_j+1) - e^(b A_j)) Fm_j / e^(b A_ks) over the few steps SOI..SOC;
        # diffusion burn from SOC on the fuel not in the pool: dQd/dt = a (F - P - Qd), Qd(SOC) = 0:
        # Qd_j = (J_j - J_soc - P (e^A_j - e^A_soc)) / e^A_j; with the premixed burn P W(tau - tau_SOC),
        # W = 1 - exp(-a_w (x/dur)^(m+1)) (Wiebe):
        # Q = P + Qd - P (1 - W) = (J - J_soc + P e^A_soc) / e^A - P (1 - W)
        w_s, w_m1 = self._w_scale, self._w_m1
        soc = float(soc)
        premix, ks, fr, tws = ck.heat_release_burn_grid(fh, a, A, eA, fm, J, Q, pe_buf, self._jbs, nb, soc,
                                                        float(soi_cad), hb, bp, w_s, w_m1)
        j_lo = ks + 1
        pe = pe_buf[: nb - j_lo]  # x w_scale (Wiebe argument), then P (1 - W)
        if w_m1 != 2.0:
            np.power(pe, w_m1, out=pe)
            np.negative(pe, out=pe)
        np.exp(pe, out=pe)
        # heat release onto the pressure grid (points k-1 .. n-1, k = first point after SOC)
        k = bisect_right(self._th_l, soc)
        if k > n - 1:
            k = n - 1
        q_s = comb_eff * m_fuel_kg * lhv * s_mr
        # everything below in scaled pressure P = p s_mr (= T/V), so T = P V needs no extra pass
        # pass 3: fired gamma, motored loss (precomputed basis) + heat release from SOC
        # one matrix product gives P3 (rows 0..n-1) and 1 - g P_mot (rows n..2n-1), g = C2 vd / w
        gs = g * s_mr
        both = self._both  # work buffer (2n points)
        np.dot(np.array((c0 * s_mr, c1 * s_mr, c2 * s_mr, -gs * c0, -gs * c1, -gs * c2, 1.0)), self._M7,
               out=both)
        # pass 4: fired with Woschni incl. the combustion term C2 vd T_ivc/(p_ivc V_ivc) (p - p_mot):
        # h ~ (w + dp_c)^0.8 = w^0.8 z^0.8 with z = 1 + g max(P3 - P_mot, 0), only from where P3 can differ;
        # z <= woschni_z_max: P3 has no loss, so the explicit term overshoots at low speed / early combustion
        i_g = self._i_gamma
        if k < i_g:
            s_z, z = k, np.empty(n - k)
        else:  # the usual case: SOC after the gamma switch
            s_z, z = i_g, self._z_sw
        t_wall = float(t_wall_k)
        x_end = ck.heat_onto_pressure_grid(pe_buf, Q, premix, j_lo, nb, self.th, tau_th, self._Bf1, self._Cf,
                                           both, self._bdq, k, q_s, self._av1, self._av0, t_wall, self._u, g,
                                           z, s_z, z_max)
        np.power(z, 0.8, out=z)
        loss = loss_k * s_mr**0.2
        step = self._step
        ck.wall_steps(self._u, z, s_z, step)
        q_wall = -loss * float(np.add.reduce(step)) / s_mr  # J
        p0 = p_ivc_pa * s_mr
        acc = self._acc  # P / C at points 1 .. n-1 (point 0: the IVC state p0)
        p_max = ck.pressure_trace(step, self._Bf1, loss, self._bdq, k, p0, self._Cf1, acc) / s_mr
        if not math.isfinite(p_max):
            raise ArithmeticError("cylinder pressure became non-finite")
        imep = (float(np.dot(acc, self._w_imep1)) + p0 * self._w_imep0) / s_mr
        p_end = acc.item(n - 2)
        ca10, ca50, ca90 = burn_angles(Q, pe_buf, a, fh, x_end, j_lo, nb - 1, tws, fr, float(soi_cad), w_s,
                                       w_m1, hb)
        j_sw = self._i_gamma - 1  # m c_v = 1 / (s_mr (g - 1)); T = P V
        t_sw = (acc.item(j_sw - 1) if j_sw > 0 else p0) * self._V_sw
        t_evo = p_end * self._V_end
        du = ((t_sw - t_ivc_k) / gm1_m + (t_evo - t_sw) / gm1_b) / s_mr
        return CycleOut(soc, ca10, ca50, ca90, imep, p_max * 1e-5, p_end / s_mr,
                        t_evo, q_wall, comb_eff * x_end, premix, du)

    def _soi_consts(self, soi_cad: float) -> tuple:
        """SOI-only quantities of :meth:`cycle` (cached per SOI value): the grid cell i0 holding SOI, SOI's
        fraction of it, the motored basis at its two points, the burn-node count, the burn grid (CAD after
        SOI and CAD aTDC) and V^(-1/3) on it."""
        if len(self._soi_cache) > 256:
            self._soi_cache.clear()
        n, dth = self.n, self.dth
        i0 = int((soi_cad - self.th0) / dth)
        i0 = 0 if 0 > i0 else i0
        i0 = n - 2 if n - 2 < i0 else i0
        fs = (soi_cad - self._th_l[i0]) / dth
        nb = int((self._evo - soi_cad) / self._hb) + 2
        nb = self._tau_b.size if self._tau_b.size < nb else nb
        tau = self._tau_b[:nb]
        m0, m1, m2 = self._m0_l, self._m1_l, self._m2_l
        bufs = self._nb_bufs.get(nb)
        if bufs is None:  # per burn-node count: a, A, e^A, fh, fh's step means, J (A[0] = J[0] = 0), Q, pe
            e, z = np.empty, np.zeros
            bufs = self._nb_bufs[nb] = (e(nb), z(nb), e(nb), e(nb), e(nb - 1), z(nb), e(nb), e(nb))
        sc = (i0, fs, m0[i0], m1[i0], m2[i0], m0[i0 + 1], m1[i0 + 1], m2[i0 + 1], nb, tau, tau + soi_cad,
              self._v13(soi_cad, nb), bufs)
        self._soi_cache[soi_cad] = sc
        return sc

    def _rpm_consts(self, n_rpm: float) -> tuple:
        """Speed-only factors of :meth:`cycle` (cached per speed): the motored loss factor (a_s = .
        p_ivc^0.8 T_ivc^-0.55), s per CAD, the knock-integral factor, the turbulence decay
        rate per CAD and its tables, the combustion-term factor g = C2 V_d / w, the fired loss factor
        (x s_mr^0.2) and ln of the mixing-rate factor's speed part."""
        if len(self._rpm_cache) > 64:
            self._rpm_cache.clear()
        c = self.c
        w = c.woschni_c1 * self.sp_coef * n_rpm  # Woschni gas velocity (motored part), m/s
        dts = self.dth / (6.0 * n_rpm)  # s per pressure-grid step
        ms_cad = 1000.0 / (6.0 * n_rpm)  # ms per CAD
        cd = c.c_diss_per_ms * ms_cad  # 1/CAD
        h1s, e1s = self._turb_tables(cd)
        wk = self._woschni_k * (1e-3 * w) ** 0.8
        ln_mix = math.log(0.5 * self._hb * c.c_mod_per_ms * ms_cad)
        rc = (wk * dts, ms_cad * 1e-3, ms_cad / c.tau_A_ms * 1e-5**c.tau_p_exp, cd, h1s, e1s,
              c.woschni_c2 * self.vd / w, -(wk * 0.5 * dts), ln_mix)
        self._rpm_cache[n_rpm] = rc
        return rc

    def _turb_tables(self, cd: float) -> tuple[np.ndarray, np.ndarray]:
        """sqrt((1 - e^-cd tau) / (cd tau)) (1 at tau = 0) and e^(-cd tau / 2) on the burn grid, per cd."""
        t = self._turb_cache.get(cd)
        if t is None:
            if len(self._turb_cache) > 64:
                self._turb_cache.clear()
            x = cd * self._tau_b
            h = np.ones_like(x)
            h[1:] = np.sqrt(-np.expm1(-x[1:]) / x[1:])
            t = self._turb_cache[cd] = (h, np.exp(-0.5 * x))
        return t

    def _v13(self, soi_cad: float, nb: int) -> np.ndarray:
        """V^(-1/3) at the ``nb`` burn nodes SOI + j hb (linear interpolation in the 8-per-step table)."""
        u = (soi_cad - self._vt_th0) * self._vt_inv
        j0 = int(u)
        end = j0 + 8 * (nb - 1) + 1
        if j0 < 0 or end >= self._vt.size:
            return np.interp(self._tau_b[:nb] + soi_cad, self._vt_th, self._vt)
        f = (soi_cad - self._vt_th_l[j0]) * self._vt_inv
        v = self._dvt[j0:end:8] * f
        v += self._vt[j0:end:8]
        return v

    def _motored(self, c0: float, c1: float, c2: float, s_mr: float) -> CycleOut:
        """Motored (or misfired) cycle from the basis coefficients c0 = p_ivc (Pa), c1, c2 (module doc)."""
        M = self._M_m
        p_mot = c0 * M[0] + c1 * M[1] + c2 * M[2]
        p_max = p_mot.item(p_mot.argmax())
        imep = c0 * self._imep_m[0] + c1 * self._imep_m[1] + c2 * self._imep_m[2]
        p_end = p_mot.item(p_mot.size - 1)
        q_wall = c1 * self._q1sum - c2 * self._q0sum
        t_end = p_end * self._V_end * s_mr
        du = (t_end - c0 * self._V0 * s_mr) / ((self.c.gamma_motored - 1.0) * s_mr)  # one gamma throughout
        return CycleOut(None, None, None, None, float(imep), p_max * 1e-5, p_end, t_end, q_wall, 0.0, 0.0, du)
