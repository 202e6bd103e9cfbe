"""Crank-angle resolved gas exchange of one cylinder, EVO -> IVC, with an exhaust-branch pulse model.

The cylinder is an open single zone (ideal gas, one gamma) between its exhaust branch and the intake manifold:

* valve flow: compressible isentropic orifice (Heywood, app. C), subcritical and choked, both directions,
  m_dot = C_D A_c p0 / sqrt(R T0) Psi(pT/p0), Psi = sqrt(2g/(g-1) (pr^(2/g) - pr^((g+1)/g))) (pr > pr_crit),
  Psi* = sqrt(g) (2/(g+1))^((g+1)/(2(g-1))) (choked); below a 1 % pressure difference Psi is continued
  linearly to 0 (removes the infinite slope at pr -> 1, Heywood's form is unchanged elsewhere).
  Reference area: curtain pi D L per valve, C_D(L/D) from the engine file; lift from a smooth cam profile
  L_max sin(pi x)^k between the opening and closing angles.
* first law: dU = -p dV + sum(h_src dm) + dQ_wall. Per step: exact isentropic volume change
  (E -> E (V_j/V_j+1)^(g-1), E = m T), then the valve flows linearised in the cylinder pressure and solved
  implicitly with the energy equation (one scalar linear solve per step: stable at any step on the coarse
  grid; the sqrt flow law is stiff near pressure equality). The flows actually applied are then booked:
  mass, energy and composition balances are exact to round-off (tested).
* wall heat: Woschni with the gas-exchange coefficient C1 = 6.18, lumped wall temperature from the engine.
* composition: residual (gas that left the cylinder's previous combustion or came back from the exhaust
  branch) vs fresh charge (intake gas incl. its EGR), and O2 mass. Gas pushed into the intake port during the
  overlap is held in a port buffer and re-enters first.
* exhaust branch pressure: the air path's mean p_em plus the pulses of the branch's cylinders (3 + 3 split,
  firing order from the geometry). A branch volume V_b filled by blowdown pulses (mass m_bd each, width w)
  and emptied linearly through the turbine: dp/dtheta = R T_em/V_b (q - q_mean) - p/tau. Its periodic
  (720 CAD) solution for a rectangular pulse is closed form and is evaluated on the step mid-points; the
  cycle mean of the pulse is zero, so the mean stays the air path's p_em.
  m_bd = m_EVO (1 - (p_em/p_EVO)^(1/g)) from each cylinder's last EVO state.

Grid: ``event_cad`` (4 CAD) over EVO..EVO+40 (blowdown) and IVC-20..IVC, ``overlap_cad`` (3 CAD) over
IVO-10..EVC+10, ``coarse_cad`` (12 CAD) elsewhere: 61 steps EVO -> IVC for the Maxxforce 13 events. Against a
0.25 CAD solution this grid puts x_r about +0.005-0.007 high (first-order implicit steps), P_IVC -0.3 %,
T_IVC within 1 K (tests/plant/test_gas_exchange.py bounds the difference).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .config import Cylinders, GasExchange, Geometry, Valves

_PR_LIN = 0.99  # Psi is linear in pr above this pressure ratio (see module docstring)
_WINDOWS = ((0.0, 40.0), (-10.0, 10.0), (-20.0, 0.0))  # fine windows around EVO, IVO..EVC, IVC (CAD)


class GasExchangeOut(NamedTuple):
    """IVC state from one gas exchange, plus the balance terms over EVO -> IVC (SI units)."""

    p_ivc_pa: float
    t_ivc_k: float
    m_ivc_kg: float
    x_r: float  #: residual mass fraction at IVC, -
    x_o2: float  #: O2 mass fraction at IVC, -
    q_wall_j: float  #: heat from the gas to the wall, J (> 0: gas loses heat)
    m_evo_kg: float
    u_evo_j: float  #: internal energy at EVO, J (c_v T m)
    u_ivc_j: float
    m_in_kg: float  #: net mass through the intake valve (into the cylinder), kg
    m_ex_kg: float  #: net mass through the exhaust valve (into the cylinder), kg
    h_in_j: float  #: net enthalpy through the intake valve, J
    h_ex_j: float  #: net enthalpy through the exhaust valve, J
    work_j: float  #: work done by the gas on the piston, J
    port_kg: float  #: gas left in the intake-port buffer at IVC (counted in m_in), kg


def cylinder_volume(geo: Geometry, theta_cad: np.ndarray) -> np.ndarray:
    """Cylinder volume (m^3) at crank angles (CAD, any offset of 360)."""
    a = geo.stroke_m / 2.0
    ap = math.pi * geo.bore_m**2 / 4.0
    vc = ap * geo.stroke_m / (geo.compression_ratio - 1.0)
    r = np.radians(theta_cad)
    return vc + ap * (geo.conrod_m + a - a * np.cos(r) - np.sqrt(geo.conrod_m**2 - (a * np.sin(r)) ** 2))


def valve_cda(theta: np.ndarray, open_cad: float, close_cad: float, n: int, d: float, l_max: float, k: float,
              ld: tuple[float, ...], cd: tuple[float, ...]) -> np.ndarray:
    """Effective flow area C_D pi D L x n (m^2) of a valve set at crank angles ``theta`` (CAD)."""
    x = np.clip((theta - open_cad) / (close_cad - open_cad), 0.0, 1.0)
    # exactly shut outside the opening (sin(pi) = 1.2e-16 would leave a 1e-27 m^2 leak)
    lift = np.where((x > 0.0) & (x < 1.0), l_max * np.sin(math.pi * x) ** k, 0.0)
    return n * np.interp(lift / d, ld, cd) * math.pi * d * lift


class GasExchangeModel:
    """Precomputed grid, volumes, valve areas and pulse phases; :meth:`run` integrates one cylinder.

    Parameters
    ----------
    geo, valves, gx, cyl : Geometry, Valves, GasExchange, Cylinders
        Engine-file sections (angles in CAD aTDC firing; the gas exchange runs from EVO to IVC + 720).
    """

    def __init__(self, geo: Geometry, valves: Valves, gx: GasExchange, cyl: Cylinders) -> None:
        self.geo, self.gx = geo, gx
        g = gx.gamma
        self.g, self.R, self.cv = g, gx.r_gas, gx.r_gas / (g - 1.0)
        start, end = geo.evo_cad, geo.ivc_cad + 720.0
        ivo, evc = geo.ivo_cad + 720.0, geo.evc_cad
        fs = (gx.event_cad, gx.overlap_cad, gx.event_cad)
        fine = [(start + _WINDOWS[0][0], start + _WINDOWS[0][1], fs[0]),
                (ivo + _WINDOWS[1][0], evc + _WINDOWS[1][1], fs[1]),
                (end + _WINDOWS[2][0], end + _WINDOWS[2][1], fs[2])]
        nodes = [start]
        while nodes[-1] < end - 1e-9:
            t = nodes[-1]
            step = gx.coarse_cad
            for a, b, st in fine:
                if a - 1e-9 <= t < b - 1e-9:
                    step = min(step, st)
            nxt = min(t + step, end)
            for a, _b, _s in fine:  # do not jump over the start of a fine window
                if t < a - 1e-9 < nxt:
                    nxt = a
            nodes.append(nxt)
        th = np.array(nodes)
        self.theta = th
        self.n_steps = th.size - 1
        mid = 0.5 * (th[1:] + th[:-1])
        self.dtheta = np.diff(th)
        V = cylinder_volume(geo, th)
        self.V = V
        self.v_evo, self.v_ivc = float(V[0]), float(V[-1])
        self._V1 = V[1:].tolist()
        self._rv = ((V[:-1] / V[1:]) ** (g - 1.0)).tolist()  # isentropic E factor per step
        ex = valve_cda(mid, geo.evo_cad, geo.evc_cad, valves.exhaust_count, valves.exhaust_diameter_m,
                       valves.exhaust_max_lift_m, valves.lift_shape_exp, valves.cd_ld, valves.cd_exhaust)
        im = valve_cda(mid, ivo, end, valves.intake_count, valves.intake_diameter_m, valves.intake_max_lift_m,
                       valves.lift_shape_exp, valves.cd_ld, valves.cd_intake)
        self.cda_ex, self.cda_in = ex, im
        self._ex = ex.tolist()
        self._in = [(im * (1.0 + off)).tolist() for off in cyl.intake_cd_rel_offset]
        # Woschni area x constant (h = 3.26 B^-0.2 p[kPa]^0.8 T^-0.55 w^0.8); wall area at the step mid-point
        ap = math.pi * geo.bore_m**2 / 4.0
        vm = cylinder_volume(geo, mid)
        area = 2.0 * ap + math.pi * geo.bore_m * (vm / ap)
        self._hA = (3.26 * geo.bore_m**-0.2 * 1e-3**0.8 * area * self.dtheta).tolist()  # x w^0.8 / (6 N)
        self._sp_coef = 2.0 * geo.stroke_m / 60.0
        # per step: R/V_j+1, 1 - isentropic factor, dtheta; runs of one valve state per cylinder (see _tables)
        self._c = (gx.r_gas / V[1:]).tolist()
        self._w1 = [1.0 - r for r in self._rv]
        self._dd = self.dtheta.tolist()
        self._runs: list[list[tuple[int, int, int]]] = []
        for ins in self._in:
            kinds = [(ce > 0.0) + 2 * (ci > 0.0) for ce, ci in zip(self._ex, ins, strict=True)]
            runs: list[tuple[int, int, int]] = []
            for j, kd in enumerate(kinds):
                if runs and runs[-1][0] == kd:
                    runs[-1] = (kd, runs[-1][1], j + 1)
                else:
                    runs.append((kd, j, j + 1))
            self._runs.append(runs)
        self._tab_cache: dict[tuple[int, float], list[tuple[int, int, int, list[tuple[float, ...]]]]] = {}
        # exhaust pulses: phases (CAD after each branch-mate's EVO) of the step mid-points, per cylinder
        n = geo.n_cyl
        pos = {c: k for k, c in enumerate(geo.firing_order)}
        self.mates: list[list[int]] = []
        self._phase: list[np.ndarray] = []
        for i in range(1, n + 1):
            mates = [j for j in range(1, n + 1) if gx.exhaust_branch[j - 1] == gx.exhaust_branch[i - 1]]
            mates.sort(key=lambda j: (pos[j] - pos[i]) % n)  # own cylinder first
            self.mates.append([j - 1 for j in mates])
            lag = np.array([720.0 / n * ((pos[j] - pos[i]) % n) for j in mates])
            self._phase.append(np.mod(mid[None, :] - (geo.evo_cad + lag[:, None]), 720.0))
        self._gain = cyl.pulse_rel_gain
        self._w = gx.blowdown_width_cad
        self._mask = [(ph < self._w).astype(float) for ph in self._phase]
        self._maskc = [1.0 - m for m in self._mask]
        # orifice constants
        self._c1 = 2.0 * g / (g - 1.0)
        self._pr_crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
        self._psi_crit = math.sqrt(g) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
        s = _PR_LIN ** (1.0 / g)
        self._psi_lin = math.sqrt(self._c1 * s * (s - _PR_LIN)) / (1.0 - _PR_LIN)  # Psi = psi_lin (1 - pr)

    def blowdown_mass(self, p_evo: float, t_evo: float, p_em: float) -> float:
        """Mass (kg) above the exhaust pressure at EVO that leaves in the blowdown (isentropic estimate)."""
        m = p_evo * self.v_evo / (self.R * t_evo)
        return m * max(0.0, 1.0 - (p_em / p_evo) ** (1.0 / self.g)) if p_evo > p_em else 0.0

    def branch_pressure(self, cylinder: int, p_em: float, t_em: float, tau_cad: float,
                        m_bd: list[float]) -> np.ndarray:
        """Exhaust pressure (Pa) at the valve of ``cylinder`` (1..n) at the step mid-points.

        ``m_bd`` are the blowdown masses (kg) of the branch-mates in :attr:`mates` order (own first);
        ``tau_cad`` the emptying time constant of the branch (CAD).
        """
        i = cylinder - 1
        w, T = self._w, 720.0
        tau = max(tau_cad, 1e-3)
        aw = math.exp(-w / tau)
        tw = tau / w
        y0 = tw * (1.0 - aw) * math.exp(-(T - w) / tau) / (1.0 - math.exp(-T / tau))
        yw = tw * (1.0 - aw) + y0 * aw
        # Y_j = E_j (mask_j (y0 - tw) + (1 - mask_j) yw / aw) + mask_j tw per mate j, E = exp(-phase / tau):
        # dp = k (sum_j m_j Y_j - sum_j m_j tau / T) as one product of the (3 mates x 3 terms) rows
        ph, mask = self._phase[i], self._mask[i]
        nm = ph.shape[0]
        rows = np.empty((3 * nm, ph.shape[1]))
        E = np.multiply(ph, -1.0 / tau, out=rows[2 * nm :])
        np.exp(E, out=E)
        np.multiply(E, mask, out=rows[:nm])
        np.multiply(E, self._maskc[i], out=rows[nm : 2 * nm])
        rows[2 * nm :] = mask
        k = self.R * t_em / self.gx.branch_volume_m3 * self._gain[i]
        a, b, c = k * (y0 - tw), k * (yw / aw), k * tw
        coef = np.array([m * a for m in m_bd] + [m * b for m in m_bd] + [m * c for m in m_bd])
        p = np.dot(coef, rows)
        p += p_em - k * sum(m_bd) * tau / T
        return np.maximum(p, 0.3 * p_em, out=p)

    def _tables(self, cylinder: int, n_rpm: float) -> list[tuple[int, int, int, list[tuple[float, ...]]]]:
        """Per-step tuples of ``cylinder`` (1..n) at ``n_rpm``, grouped in runs of one valve state.

        Returns (kind, first step, end step, step tuples) per run; kind 0: both valves closed, 1: exhaust
        only, 2: intake only, 3: both open. A step tuple holds (R/V_j+1, isentropic factor, 1 - factor,
        [C_D A exhaust / sqrt(R)], [C_D A intake / sqrt(R)], Woschni hA x (C1 c_m)^0.8 dt/dCAD, dt (s),
        gamma dt). Cached per speed.
        """
        key = (cylinder, n_rpm)
        t = self._tab_cache.get(key)
        if t is not None:
            return t
        if len(self._tab_cache) > 96:
            self._tab_cache.clear()
        g = self.g
        dts = 1.0 / (6.0 * n_rpm)  # s per CAD
        wq = (self.gx.woschni_c1 * self._sp_coef * n_rpm) ** 0.8 * dts  # hA wq p^0.8 T^-0.55: J/K per step
        ins = self._in[cylinder - 1]
        ir = 1.0 / math.sqrt(self.R)
        t = []
        for kind, a, b in self._runs[cylinder - 1]:
            cols = [self._c[a:b], self._rv[a:b], self._w1[a:b]]
            if kind & 1:
                cols.append([x * ir for x in self._ex[a:b]])
            if kind & 2:
                cols.append([x * ir for x in ins[a:b]])
            cols.append([x * wq for x in self._hA[a:b]])
            if kind:
                dt = [x * dts for x in self._dd[a:b]]
                cols += [dt, [g * x for x in dt]]
            t.append((kind, a, b, list(zip(*cols, strict=True))))
        self._tab_cache[key] = t
        return t

    def run(self, cylinder: int, p_evo: float, t_evo: float, x_o2_evo: float, p_b: list[float],
            p_im: float, t_im: float, x_o2_im: float, t_em: float, x_o2_em: float, n_rpm: float,
            t_wall: float) -> GasExchangeOut:
        """Integrate the gas exchange of ``cylinder`` (1..n) from its EVO state to IVC.

        Parameters
        ----------
        p_evo, t_evo, x_o2_evo : float
            Cylinder state at EVO (Pa, K, O2 mass fraction).
        p_b : list of float
            Exhaust pressure at the valve per step (Pa), see :meth:`branch_pressure` (only the steps with the
            exhaust valve open are read).
        p_im, t_im, x_o2_im : float
            Intake manifold / runner state (Pa, K, O2 mass fraction incl. EGR).
        t_em, x_o2_em : float
            Temperature and O2 fraction of exhaust-branch gas flowing back (K, -).
        n_rpm, t_wall : float
            Engine speed (rpm) and wall temperature (K).

        The steps are integrated in runs of one valve state (exhaust only, overlap, intake only), each loop
        carrying only the terms of its open valves; the per-step arithmetic is the same in every loop (speed
        work: sqrt(T) shared by the wall heat and the outflow orifice, c_v applied to the work and enthalpy
        sums at the end; results as before to round-off).
        """
        if len(p_b) != self.n_steps:
            raise ValueError(f"p_b: expected {self.n_steps} values, got {len(p_b)}")
        R, g, cv = self.R, self.g, self.cv
        c1, prc, psc, psl = self._c1, self._pr_crit, self._psi_crit, self._psi_lin
        prl = _PR_LIN
        inv_g = 1.0 / g
        inv_cv = 1.0 / cv
        gp1 = 1.0 + inv_g
        two_ig = 2.0 * inv_g
        sqrt = math.sqrt
        m = p_evo * self.v_evo / (R * t_evo)
        E = m * t_evo  # m T (kg K); U = cv E
        mb, mo = m, m * x_o2_evo
        m0, u0 = m, cv * E
        # intake-port buffer (gas pushed back during the overlap), re-enters first
        bm = bE = bb = bo = 0.0
        m_in = m_ex = h_in = h_ex = work = q_wall = 0.0
        kin = 1.0 / sqrt(t_im)  # x C_D A / sqrt(R) from the tables: 1 / sqrt(R T)
        kem = 1.0 / sqrt(t_em)
        gtem = g * t_em
        for kind, a, b, rows in self._tables(cylinder, n_rpm):
            if kind == 1:  # exhaust valve only (blowdown, exhaust stroke): the intake port buffer is empty
                for (c, rv, w1, ce, hAw, dt, gdt), pm in zip(rows, p_b[a:b], strict=True):
                    work += E * w1
                    E *= rv
                    T = E / m
                    p = c * E
                    # wall heat (explicit, Woschni gas-exchange C1): p^0.8 T^-0.55 = (p/T)^0.8 T^0.25
                    sT = sqrt(T)
                    q = hAw * (c * m) ** 0.8 * sqrt(sT) * (t_wall - T)  # J into the gas
                    qc = q * inv_cv
                    if pm >= p:  # inflow from the branch
                        pr = p / pm
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        k = ce * kem
                        Fe, De = k * pm * psi, k * dpsi
                        w_ = gdt * t_em
                    else:
                        pr = pm / p
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        k = -ce / sT  # ce: C_D A / sqrt(R)
                        Fe, De = k * p * psi, k * (psi - pr * dpsi)
                        w_ = gdt * T
                    dp = c * (E + qc + w_ * (Fe - De * p)) / (1.0 - c * w_ * De) - p
                    dme = dt * (Fe + De * dp)
                    if dme < -0.5 * m:
                        dme = -0.5 * m
                    if dme >= 0.0:
                        he = gtem * dme
                        mb += dme
                        mo += dme * x_o2_em
                    else:
                        he = g * T * dme
                        f = 1.0 + dme / m
                        mb *= f
                        mo *= f
                    E += qc + he
                    m += dme
                    q_wall -= q
                    m_ex += dme
                    h_ex += he
            elif kind == 2:  # intake valve only (intake stroke to IVC)
                for c, rv, w1, ci, hAw, dt, gdt in rows:
                    work += E * w1
                    E *= rv
                    T = E / m
                    p = c * E
                    sT = sqrt(T)
                    q = hAw * (c * m) ** 0.8 * sqrt(sT) * (t_wall - T)
                    qc = q * inv_cv
                    if p_im >= p:
                        pr = p / p_im
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        if bm > 0.0:
                            Ti = bE / bm
                            k = ci / sqrt(Ti)
                        else:
                            Ti = t_im
                            k = ci * kin
                        Fi, Di = k * p_im * psi, k * dpsi
                    else:
                        pr = p_im / p
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        Ti = T
                        k = -ci / sT  # ci: C_D A / sqrt(R)
                        Fi, Di = k * p * psi, k * (psi - pr * dpsi)
                    w_ = gdt * Ti
                    dp = c * (E + qc + w_ * (Fi - Di * p)) / (1.0 - c * w_ * Di) - p
                    dmi = dt * (Fi + Di * dp)
                    if dmi < -0.5 * m:
                        dmi = -0.5 * m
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
                        xb, xo = mb / m, mo / m
                        hi = g * T * dmi
                        bm -= dmi
                        bE -= T * dmi
                        bb -= dmi * xb
                        bo -= dmi * xo
                        mb += dmi * xb
                        mo += dmi * xo
                    E += qc + hi
                    m += dmi
                    q_wall -= q
                    m_in += dmi
                    h_in += hi
            elif kind == 3:  # valve overlap: both valves open
                for (c, rv, w1, ce, ci, hAw, dt, gdt), pm in zip(rows, p_b[a:b], strict=True):
                    work += E * w1
                    E *= rv
                    T = E / m
                    p = c * E
                    sT = sqrt(T)
                    q = hAw * (c * m) ** 0.8 * sqrt(sT) * (t_wall - T)
                    qc = q * inv_cv
                    # exhaust valve
                    if pm >= p:  # inflow from the branch
                        pr = p / pm
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        k = ce * kem
                        Fe, De = k * pm * psi, k * dpsi
                        w_ = gdt * t_em
                    else:
                        pr = pm / p
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        k = -ce / sT  # ce: C_D A / sqrt(R)
                        Fe, De = k * p * psi, k * (psi - pr * dpsi)
                        w_ = gdt * T
                    a_num = E + qc + w_ * (Fe - De * p)
                    a_den = 1.0 - c * w_ * De
                    # intake valve
                    if p_im >= p:
                        pr = p / p_im
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
                        if bm > 0.0:
                            Ti = bE / bm
                            k = ci / sqrt(Ti)
                        else:
                            Ti = t_im
                            k = ci * kin
                        Fi, Di = k * p_im * psi, k * dpsi
                    else:
                        pr = p_im / p
                        if pr <= prc:
                            psi, dpsi = psc, 0.0
                        elif pr < prl:
                            s = pr**inv_g
                            cs = c1 * s
                            psi = sqrt(cs * (s - pr))
                            dpsi = cs * (two_ig * s / pr - gp1) / (2.0 * psi)
                        else:
                            psi, dpsi = psl * (1.0 - pr), -psl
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
                    if dme >= 0.0:
                        he = gtem * dme
                        mb += dme
                        mo += dme * x_o2_em
                    else:
                        he = g * T * dme
                        mb += dme * xb
                        mo += dme * xo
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
                    q_wall -= q
                    m_in += dmi
                    m_ex += dme
                    h_in += hi
                    h_ex += he
            else:  # both valves closed: compression/expansion with wall heat only
                for c, rv, w1, hAw in rows:
                    work += E * w1
                    E *= rv
                    T = E / m
                    q = hAw * (c * m) ** 0.8 * sqrt(sqrt(T)) * (t_wall - T)
                    E += q * inv_cv
                    q_wall -= q
        t_ivc = E / m
        return GasExchangeOut(
            R * E / self.v_ivc, t_ivc, m, mb / m, mo / m, q_wall, m0, u0, cv * E, m_in, m_ex, cv * h_in,
            cv * h_ex, cv * work, bm,
        )
