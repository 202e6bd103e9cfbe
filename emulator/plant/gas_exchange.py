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

The per-step loop and the branch pressure are compiled with numba (:mod:`emulator.plant._kernels`, on the
per-cylinder step tables built here); this module keeps the grid, the tables and the interface.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import partial
from typing import NamedTuple

import numpy as np

from . import _kernels
from ._kernels import _PR_LIN  # Psi is linear in pr above this pressure ratio (see module docstring)
from .config import Cylinders, GasExchange, Geometry, Valves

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


_make_out = partial(tuple.__new__, GasExchangeOut)  # GasExchangeOut._make without its length check
_F64 = np.dtype(np.float64)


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
        rv = (V[:-1] / V[1:]) ** (g - 1.0)  # isentropic E factor per step
        ex = valve_cda(mid, geo.evo_cad, geo.evc_cad, valves.exhaust_count, valves.exhaust_diameter_m,
                       valves.exhaust_max_lift_m, valves.lift_shape_exp, valves.cd_ld, valves.cd_exhaust)
        im = valve_cda(mid, ivo, end, valves.intake_count, valves.intake_diameter_m, valves.intake_max_lift_m,
                       valves.lift_shape_exp, valves.cd_ld, valves.cd_intake)
        self.cda_ex, self.cda_in = ex, im
        # Woschni area x constant (h = 3.26 B^-0.2 p[kPa]^0.8 T^-0.55 w^0.8); wall area at the step mid-point
        ap = math.pi * geo.bore_m**2 / 4.0
        vm = cylinder_volume(geo, mid)
        area = 2.0 * ap + math.pi * geo.bore_m * (vm / ap)
        hA = 3.26 * geo.bore_m**-0.2 * 1e-3**0.8 * area * self.dtheta  # x w^0.8 / (6 N), see run()
        self._sp_coef = 2.0 * geo.stroke_m / 60.0
        # per cylinder, per step (the kernel's tables): R/V_j+1, rv, 1 - rv, C_D A exhaust / sqrt(R),
        # C_D A intake / sqrt(R) (with the cylinder's C_D offset), hA, dtheta; valve state 0/1/2/3 (closed,
        # exhaust, intake, both)
        ir = 1.0 / math.sqrt(gx.r_gas)
        self._tab: list[np.ndarray] = []
        self._kind: list[np.ndarray] = []
        for off in cyl.intake_cd_rel_offset:
            ins = im * (1.0 + off)
            self._tab.append(np.ascontiguousarray(np.stack(
                [gx.r_gas / V[1:], rv, 1.0 - rv, ex * ir, ins * ir, hA, self.dtheta]), dtype=np.float64))
            self._kind.append(((ex > 0.0) + 2 * (ins > 0.0)).astype(np.int64))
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
        self._w = float(gx.blowdown_width_cad)
        # orifice constants
        self._c1 = 2.0 * g / (g - 1.0)
        self._pr_crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
        self._psi_crit = math.sqrt(g) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
        s = _PR_LIN ** (1.0 / g)
        self._psi_lin = math.sqrt(self._c1 * s * (s - _PR_LIN)) / (1.0 - _PR_LIN)  # Psi = psi_lin (1 - pr)
        # scalar constants of the kernel, in its order
        self._gc = np.array([self.R, g, self.cv, self._c1, self._pr_crit, self._psi_crit, self._psi_lin,
                             self.v_evo, self.v_ivc])
        self._speed_factors: dict[float, tuple[float, float]] = {}  # per rpm: s per CAD, Woschni factor
        # first call of the compiled kernels here, not in a node's real-time loop: numba loads them from its
        # cache (~0.15 s once per process), or compiles them (~1.5 s, once after a change of _kernels.py)
        p_b = self.branch_pressure(1, 2.0e5, 800.0, 100.0, [0.0] * len(self._phase[0]))
        self.run(1, 5.0e5, 1000.0, 0.15, p_b, 2.0e5, 300.0, 0.2, 800.0, 0.15, 1200.0, 450.0)

    def blowdown_mass(self, p_evo: float, t_evo: float, p_em: float) -> float:
        """Mass (kg) above the exhaust pressure at EVO that leaves in the blowdown (isentropic estimate)."""
        m = p_evo * self.v_evo / (self.R * t_evo)
        return m * max(0.0, 1.0 - (p_em / p_evo) ** (1.0 / self.g)) if p_evo > p_em else 0.0

    def branch_pressure(self, cylinder: int, p_em: float, t_em: float, tau_cad: float,
                        m_bd: list[float]) -> np.ndarray:
        """Exhaust pressure (Pa) at the valve of ``cylinder`` (1..n) at the step mid-points.

        ``m_bd`` are the blowdown masses (kg) of the branch-mates in :attr:`mates` order (own first);
        ``tau_cad`` the emptying time constant of the branch (CAD). The periodic solution (module docstring)
        per step: p = p_em + k sum_j m_j (Y_j - tau / T), Y_j = E_j (y0 - tw) + tw inside mate j's pulse
        (phase < w) and E_j yw / aw after it, E_j = exp(-phase_j / tau), floored at 0.3 p_em
        (compiled loop: :func:`emulator.plant._kernels.branch_pressure`).
        """
        i = cylinder - 1
        k = self.R * t_em / self.gx.branch_volume_m3 * self._gain[i]
        return _kernels.branch_pressure(self._phase[i], self._w, float(max(tau_cad, 1e-3)), float(k),
                                        np.array(m_bd, dtype=np.float64), float(p_em))

    def run(self, cylinder: int, p_evo: float, t_evo: float, x_o2_evo: float, p_b: Sequence[float],
            p_im: float, t_im: float, x_o2_im: float, t_em: float, x_o2_em: float, n_rpm: float,
            t_wall: float) -> GasExchangeOut:
        """Integrate the gas exchange of ``cylinder`` (1..n) from its EVO state to IVC.

        Parameters
        ----------
        p_evo, t_evo, x_o2_evo : float
            Cylinder state at EVO (Pa, K, O2 mass fraction).
        p_b : sequence of float
            Exhaust pressure at the valve per step (Pa), see :meth:`branch_pressure` (an array or a list;
            only the steps with the exhaust valve open are read).
        p_im, t_im, x_o2_im : float
            Intake manifold / runner state (Pa, K, O2 mass fraction incl. EGR).
        t_em, x_o2_em : float
            Temperature and O2 fraction of exhaust-branch gas flowing back (K, -).
        n_rpm, t_wall : float
            Engine speed (rpm) and wall temperature (K).

        The step loop is compiled (:func:`emulator.plant._kernels.gas_exchange`); per step it carries only
        the terms of the open valves (sqrt(T) shared by the wall heat and the outflow orifice, c_v applied
        to the work and enthalpy sums at the end).
        """
        if len(p_b) != self.n_steps:
            raise ValueError(f"p_b: expected {self.n_steps} values, got {len(p_b)}")
        i = cylinder - 1
        sf = self._speed_factors.get(n_rpm)
        if sf is None:
            if len(self._speed_factors) > 64:
                self._speed_factors.clear()
            dts = 1.0 / (6.0 * n_rpm)  # s per CAD
            wq = (self.gx.woschni_c1 * self._sp_coef * n_rpm) ** 0.8 * dts  # hA wq p^0.8 T^-0.55: J/K/step
            sf = self._speed_factors[n_rpm] = (dts, wq)
        if type(p_b) is not np.ndarray or p_b.dtype is not _F64:
            p_b = np.asarray(p_b, dtype=np.float64)
        return _make_out(_kernels.gas_exchange(
            self._kind[i], self._tab[i], p_b, self._gc, float(p_evo), float(t_evo), float(x_o2_evo),
            float(p_im), float(t_im), float(x_o2_im), float(t_em), float(x_o2_em), float(t_wall), *sf))
