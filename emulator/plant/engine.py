"""Engine facade: air path + per-cylinder gas exchange + crank-angle combustion, walls, noise and bias.

Per cylinder the engine keeps the state its last event left behind: the EVO state (p, T, O2) that starts the
next gas exchange and drives that cylinder's blowdown pulse in its exhaust branch, the residual fraction of
its last IVC, and its lumped wall temperature with the wall heat flow of its last cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .airpath import AirPath
from .config import EngineConfig
from .cylinder import CycleOut, CylinderModel
from .errors import PlantInputError, check_range
from .gas_exchange import GasExchangeModel, GasExchangeOut
from .intake_mixing import IntakeMixing
from .sensors import SensorModels

DIESEL_DENSITY_KG_L = 0.832
@dataclass(frozen=True)
class Targets:
    """Operating-point targets set by a scenario (validated by :meth:`Engine.set_targets`).

    speed_rpm: imposed engine speed, rpm; charge_temp_K: intake manifold temperature target, K;
    boost_bar: absolute intake manifold pressure target, bar; phi: requested equivalence ratio, -;
    egr: EGR mass fraction target, -.
    """

    speed_rpm: float = 1200.0
    charge_temp_K: float = 300.0
    boost_bar: float = 1.5
    phi: float = 0.7
    egr: float = 0.25


@dataclass(frozen=True)
class NoiseConfig:
    """Random variation (all standard deviations; all OFF by default)."""

    ca50_ccv_std: float = 0.0  #: cycle-to-cycle CA50 variation, CAD
    ca50_meas_std: float = 0.0  #: combustion-analyser measurement noise, CAD
    pim_kpa_std: float = 0.0
    tim_K_std: float = 0.0
    egr_std: float = 0.0  #: on the EGR implied by the O2 sensors, fraction
    phi_std: float = 0.0
    xr_std: float = 0.0


@dataclass(frozen=True)
class SensorBias:
    """Constant sensor offsets (paper Table 11 studies)."""

    pim_bar: float = 0.0
    tim_K: float = 0.0
    egr: float = 0.0  #: applied to the intake O2 reading so that Eq. 1's EGR shifts by this fraction
    phi: float = 0.0
    xr: float = 0.0


@dataclass(frozen=True)
class Sensors:
    """Production sensor readings (with bias/noise) plus air-path internals for the proprietary frame.

    Sensor dynamics (``emulator/plant/sensors.py``): p_im_kpa / boost_kpa_gauge from the lagged MAP, t_im_K
    from the manifold thermocouple, x_o2_im / x_o2_em from the UEGOs (transport delay + t63), w_air_kg_h from
    the hot-film MAF, phi the ECU's oxygen-based estimate from the commanded fuel, the lagged MAF and the
    UEGO readings, p_em_sensor_kpa from the lagged exhaust-pressure sensor. The other fields are true
    values (speed, EGR flow, fuel, x_r estimate, p_em, turbo, actuators, egr_frac, lambda_o).
    """

    speed_rpm: float
    p_im_kpa: float
    t_im_K: float
    x_o2_im: float
    x_o2_em: float
    x_o2_amb: float
    phi: float
    w_egr_kg_h: float
    w_air_kg_h: float
    fuel_rate_l_h: float
    boost_kpa_gauge: float
    x_r: float  #: the ECU's residual-fraction estimate (true mean + bias/noise)
    p_em_kpa: float
    turbo_rpm: float
    u_vgt_pct: float
    u_egr_pct: float
    egr_frac: float  #: true mean EGR fraction
    lambda_o: float
    p_em_sensor_kpa: float  #: exhaust manifold pressure sensor reading (absolute), kPa


@dataclass(frozen=True)
class CylinderTruth:
    """True per-cylinder conditions of one event: only physical quantities (no control-model states).

    ``phi`` is the oxygen-based equivalence ratio of the cylinder's own trapped charge (the fuel injected
    into it over the O2 trapped at IVC, EGR and residual included; 0 for an unfuelled cycle); ``soc_cad``
    and ``ca50_cad`` are the start of combustion and the CA50 as the cycle burned them (CA50 with the
    cycle-to-cycle variation, before the analyser's noise), None when not fired.
    """

    egr: float
    x_r: float
    p_ivc_bar: float
    t_ivc_K: float
    phi: float
    speed_rpm: float
    soc_cad: float | None
    ca50_cad: float | None


@dataclass(frozen=True)
class CombustionResult:
    """One combustion event. CA50/SOC/burn duration are None for unfired (motored or misfired) cycles."""

    cylinder: int
    fueled: bool
    fired: bool
    soi_cad: float
    ca50_cad: float | None  #: as the analyser measures it (truth + meas noise)
    soc_cad: float | None
    burn_duration_cad: float | None  #: CA10-CA90
    imep_bar: float
    p_max_bar: float
    truth: CylinderTruth


class Engine:
    """Six-cylinder diesel plant on a dynamometer.

    Parameters
    ----------
    cfg : EngineConfig
        Engine configuration (see :func:`load_engine_config`).
    seed : int
        Seed of the numpy Generator used for all noise.
    noise : NoiseConfig, optional
        Random variation; default all off.
    bias : SensorBias, optional
        Sensor offsets; default zero.
    """

    def __init__(
        self,
        cfg: EngineConfig,
        seed: int = 0,
        noise: NoiseConfig | None = None,
        bias: SensorBias | None = None,
    ) -> None:
        self.cfg = cfg
        self.noise = noise or NoiseConfig()
        self.bias = bias or SensorBias()
        self.rng = np.random.default_rng(seed)
        self.air = AirPath(cfg.airpath, cfg.charge_temp, cfg.airpath_control, cfg.geometry.n_cyl,
                           mix_volume_m3=cfg.intake_mixing.mixer_volume_m3,
                           compression_ratio=cfg.geometry.compression_ratio)
        self.mixing = IntakeMixing(cfg.intake_mixing, cfg.geometry.n_cyl, cfg.airpath.R_a)
        self.sens = SensorModels(cfg.sensors, cfg.airpath, cfg.airpath.substep_s)
        self.air.substep_hooks = [self.mixing.run, self.sens.run]  # both advance only inside advance()
        self.cyl = CylinderModel(cfg.geometry, cfg.combustion, cfg.injection)
        self.gx = GasExchangeModel(cfg.geometry, cfg.valves, cfg.gas_exchange, cfg.cylinders)
        self.time_s = 0.0
        n = cfg.geometry.n_cyl
        #: per cylinder: EVO state (p Pa, T K, x_O2, time s, blowdown mass kg) of its last event, or None
        self._evo: list[tuple[float, float, float, float, float] | None] = [None] * n
        self._xr_last: list[float | None] = [None] * n  #: residual fraction of its last IVC
        #: lumped wall temperature, K (a warm engine: the initial value plus the jacket's coolant offset)
        self._t_wall = [cfg.walls.initial_K + off for off in cfg.cylinders.coolant_offset_K]
        self._t_wall_time = [0.0] * n  #: engine time of the last wall update, s
        self._q_wall_w = [0.0] * n  #: gas-to-wall heat flow of the last cycle, W
        self._fueled = [False] * cfg.geometry.n_cyl
        # per-event constants (config values and exact products of them, formed once)
        self._n_cyl = n
        self._soi_range = cfg.envelope.range_of("soi_cad")  #: (lo, hi, unit) of a commanded SOI
        self._stale_120 = cfg.gas_exchange.stale_cycles * 120.0  #: stale age x engine speed, s rpm
        self._afx = cfg.airpath.AFs * cfg.airpath.X_Oc
        self._fuel_factor = [1.0 + off for off in cfg.cylinders.fuel_rel_offset]
        self._coolant = [cfg.walls.coolant_K + off for off in cfg.cylinders.coolant_offset_K]
        self._wall_rc = cfg.walls.resistance_K_per_W * cfg.walls.capacity_J_per_K  #: wall time constant, s
        self._mates_other = [tuple(m[1:]) for m in self.gx.mates]  #: branch-mates after the own cylinder
        self.targets = Targets()
        self.set_targets(self.targets)
        self.air.fuel_frac = 0.0

    def set_targets(self, t: Targets) -> None:
        """Set the operating-point targets (any time).

        Raises
        ------
        PlantInputError
            If a target lies outside the model envelope (message names input and range).
        """
        for name in ("speed_rpm", "charge_temp_K", "boost_bar", "phi", "egr"):
            lo, hi, unit = self.cfg.envelope.range_of(name)
            check_range(name, getattr(t, name), lo, hi, unit)
        self.targets = t
        a = self.air
        a.n_e, a.T_target, a.boost_Pa, a.phi, a.egr_target = (
            t.speed_rpm, t.charge_temp_K, t.boost_bar * 1e5, t.phi, t.egr,
        )

    def advance(self, dt_s: float) -> None:
        """Integrate the air path, the intake mixing and the sensors by ``dt_s`` seconds (>= 0)."""
        dt = float(dt_s)
        if not (dt >= 0.0 and math.isfinite(dt)):
            raise PlantInputError(f"dt_s: expected a finite value >= 0 s, got {dt_s!r}")
        self.air.advance(dt)
        self.time_s += dt

    # ---- true mean quantities ----
    def _x_r(self) -> float:
        """Mean residual fraction of the cylinders' last gas exchanges (W-E estimate before the first)."""
        vals = [x for x in self._xr_last if x is not None]
        if vals:
            return sum(vals) / len(vals)
        return self.air.out.x_r if self.air.out.x_r > 0.0 else 0.05

    def _runner_temperature(self, runner_egr: float) -> float:
        """Temperature of the gas entering a runner whose EGR fraction is ``runner_egr``, K.

        The manifold temperature shifted by the runner's share of the two cooler outlets: a runner
        with more (hotter, cooled) EGR than the mixing zone is warmer by (e_i - e) (T_egr - T_cac)
        (adiabatic mixing of the two streams, equal heat capacities); the mean over the runners is T_im.
        """
        a = self.air
        return a.T_im + (runner_egr - a.x_mz) * (a.T_egr - a.T_cac)

    def _phi_true(self) -> float:
        return 1.0 / self.air.out.lambda_o if self.air.fuel_frac > 0.0 else self.targets.phi

    def _runner_egr(self, cylinder: int) -> float:
        """EGR mass fraction of the gas entering ``cylinder``'s (1..n_cyl) runner now, -.

        The mixing-zone EGR fraction after the plug-flow transport to that runner and the runner's
        maldistribution (near-inlet stratification and jet penetration), see ``intake_mixing.py``.
        """
        return self.mixing.runner_egr(cylinder - 1)

    def _phi_ecu(self) -> float:
        """The ECU's oxygen-based phi from the commanded fuel, the lagged MAF and the UEGO readings.

        phi = W_f (A/F)_s X_Oc / (W_ei,est X_O,im,meas) with W_ei,est = W_air,meas / (1 - EGR_est) and EGR_est
        from Eq. 1 with the (unbiased) UEGO readings; equals the true phi in steady state.
        """
        a, sn, p = self.air, self.sens, self.cfg.airpath
        if not a.fuel_frac > 0.0:
            return self.targets.phi
        x_amb = p.X_Oc
        den = x_amb - sn.o2_em
        egr = (x_amb - sn.o2_im) / den if den > 1e-4 else 0.0
        egr = 0.0 if egr < 0.0 else (0.95 if egr > 0.95 else egr)
        air_o2 = sn.maf_kg_s * sn.o2_im / (1.0 - egr)
        return a.out.W_f * p.AFs * x_amb / air_o2 if air_o2 > 1e-9 else self.targets.phi

    def sensors(self) -> Sensors:
        """Sensor readings now: the lagged sensor states with bias and, if configured, noise on top.

        Pure read: the sensor dynamics advance only in :meth:`advance` (the noise generator is drawn).
        """
        a, o, b, nz, p, sn = self.air, self.air.out, self.bias, self.noise, self.cfg.airpath, self.sens
        r = self.rng

        def n(std: float) -> float:
            return float(r.normal(0.0, std)) if std > 0.0 else 0.0

        x_amb = p.X_Oc
        egr_off = b.egr + n(nz.egr_std)
        x_o2_im = sn.o2_im - egr_off * (x_amb - sn.o2_em)
        p_im_kpa = sn.map_Pa * 1e-3 + b.pim_bar * 100.0 + n(nz.pim_kpa_std)
        return Sensors(
            speed_rpm=a.n_e,
            p_im_kpa=p_im_kpa,
            t_im_K=sn.tim_K + b.tim_K + n(nz.tim_K_std),
            x_o2_im=x_o2_im,
            x_o2_em=sn.o2_em,
            x_o2_amb=x_amb,
            phi=self._phi_ecu() + b.phi + n(nz.phi_std),
            w_egr_kg_h=o.W_egr * 3600.0,
            w_air_kg_h=sn.maf_kg_s * 3600.0,
            fuel_rate_l_h=o.W_f * 3600.0 / DIESEL_DENSITY_KG_L,
            boost_kpa_gauge=p_im_kpa - p.p_amb * 1e-3,
            x_r=self._x_r() + b.xr + n(nz.xr_std),
            p_em_kpa=a.p_em * 1e-3,
            turbo_rpm=a.w_t * 60.0 / (2.0 * math.pi),
            u_vgt_pct=o.u_vgt_pct,
            u_egr_pct=o.u_egr_pct,
            egr_frac=a.x_egr,
            lambda_o=o.lambda_o,
            p_em_sensor_kpa=sn.pem_Pa * 1e-3,
        )

    # ---- gas exchange, walls, combustion ----
    def _branch_tau_cad(self) -> float:
        """Emptying time constant of one exhaust branch (CAD): V_b p_em / (R T_em W_b dlnW/dlnp)."""
        a, p, o = self.air, self.cfg.airpath, self.air.out
        w_b = max(1e-3, 0.5 * (o.W_ei + o.W_f))
        pi_t = min(p.p_amb / a.p_em, 0.9999)
        pk = pi_t**p.K_t
        n_t = 1.0 + 0.5 * p.K_t * pk / (1.0 - pk)  # d ln W_t / d ln p_em of the W-E turbine
        tau_s = min(1.0, self.cfg.gas_exchange.branch_volume_m3 * a.p_em / (p.R_e * o.T_em * w_b * n_t))
        return tau_s * 6.0 * a.n_e

    def _default_evo(self) -> tuple[float, float, float]:
        """EVO state of a motored cycle from the intake state (start of a warm-up cycle): the closed charge
        taken IVC -> EVO on the cylinder model's motored polytrope (``combustion.gamma_motored``, the exponent
        of its motored trace; the wall loss is left out of this first guess)."""
        a, gx = self.air, self.gx
        r = gx.v_ivc / gx.v_evo
        k = self.cfg.combustion.gamma_motored
        return a.p_im * r**k, a.T_im * r ** (k - 1.0), a.X_Oim

    def _evo_state(self, i: int) -> tuple[float, float, float] | None:
        """Cylinder i's (0-based) last EVO state if it is recent, else None."""
        e = self._evo[i]
        if e is None:
            return None
        if self.time_s - e[3] > self._stale_120 / self.air.n_e:
            return None
        return e[0], e[1], e[2]

    def _gas_exchange(self, cylinder: int, evo: tuple[float, float, float]) -> tuple[GasExchangeOut, float]:
        """Gas exchange of ``cylinder`` from ``evo`` with the manifolds now: (result, runner EGR)."""
        a, gx, p = self.air, self.gx, self.cfg.airpath
        i = cylinder - 1
        p_em, t_em = a.p_em, a.out.T_em
        own = gx.blowdown_mass(evo[0], evo[1], p_em)
        stale = self.time_s - self._stale_120 / a.n_e
        m_bd = [own]
        evos = self._evo
        for j in self._mates_other[i]:  # branch-mates: blowdown mass stored at their last EVO (own if stale)
            e = evos[j]
            m_bd.append(e[4] if e is not None and e[3] >= stale else own)
        p_b = gx.branch_pressure(cylinder, p_em, t_em, self._branch_tau_cad(), m_bd)
        egr = self.mixing.runner_egr(i)  # = self._runner_egr(cylinder)
        x_chg = (1.0 - egr) * p.X_Oc + egr * a.X_Oem
        out = gx.run(cylinder, evo[0], evo[1], evo[2], p_b, a.p_im, self._runner_temperature(egr), x_chg,
                     t_em, a.X_Oem, a.n_e, self._t_wall[i])
        return out, egr

    def _fuel_kg(self, cylinder: int) -> float:
        """Fuel delivered to ``cylinder`` this cycle (the air path's command x the injector drift), kg."""
        a = self.air
        m = self._phi_true() * a.out.W_ei * a.X_Oim / self._afx * 120.0 / (a.n_e * self._n_cyl)
        return m * self._fuel_factor[cylinder - 1]

    def _cycle(self, cylinder: int, soi_cmd: float, m_f: float, evo: tuple[float, float, float]
               ) -> tuple[GasExchangeOut, float, float, CycleOut, tuple[float, float, float]]:
        """Gas exchange + closed cycle: (gas exchange, runner EGR, phi, cycle, next EVO state)."""
        p = self.cfg.airpath
        g, egr = self._gas_exchange(cylinder, evo)
        phi = m_f * p.AFs * p.X_Oc / max(1e-12, g.m_ivc_kg * g.x_o2)
        soi = soi_cmd + self.cfg.cylinders.soi_offset_cad[cylinder - 1]
        out = self.cyl.cycle(g.p_ivc_pa, g.t_ivc_k, self.air.n_e, phi, g.x_o2, soi, m_f,
                             self._t_wall[cylinder - 1])
        m_b = out.x_burn * m_f
        x_o2_evo = max(0.0, (g.m_ivc_kg * g.x_o2 - m_b * p.AFs * p.X_Oc) / (g.m_ivc_kg + m_b))
        evo_next = (out.p_evo_pa, out.t_evo_k, x_o2_evo)
        if not (out.p_evo_pa > 0.2 * self.air.p_im and out.t_evo_k > 250.0):  # guard: never start from a
            evo_next = (*self._default_evo()[:2], x_o2_evo)  # non-physical EVO state (extreme SOI)
        return g, egr, phi, out, evo_next

    def _update_wall(self, i: int) -> None:
        """Advance cylinder i's (0-based) wall temperature to now with its last cycle's heat flow."""
        dt = self.time_s - self._t_wall_time[i]
        if dt > 0.0:
            t_ss = self._coolant[i] + self.cfg.walls.resistance_K_per_W * self._q_wall_w[i]
            f = math.exp(-dt / self._wall_rc)
            self._t_wall[i] = t_ss + (self._t_wall[i] - t_ss) * f
        self._t_wall_time[i] = self.time_s

    def wall_temperature_K(self, cylinder: int) -> float:
        """Lumped wall temperature of ``cylinder`` (1..n) at its last event, K."""
        return self._t_wall[cylinder - 1]

    def cylinder_state(self, cylinder: int) -> tuple[float, float, float, float, float, float, float]:
        """True IVC state of a cylinder's gas exchange now (nothing stored): (egr, x_r, p_ivc_Pa, T_ivc_K,
        phi, x_o2, x_dil) with phi for the nominal fuel; x_dil = runner EGR + x_r."""
        evo = self._evo_state(cylinder - 1) or self._default_evo()
        g, egr = self._gas_exchange(cylinder, evo)
        p = self.cfg.airpath
        phi = self._fuel_kg(cylinder) * p.AFs * p.X_Oc / max(1e-12, g.m_ivc_kg * g.x_o2)
        return egr, g.x_r, g.p_ivc_pa, g.t_ivc_k, phi, g.x_o2, egr + g.x_r

    def combust(self, cylinder: int, soi_cad: float, fueled: bool = True) -> CombustionResult:
        """Run one combustion event of ``cylinder`` (1..n_cyl) now.

        The cylinder's gas exchange (from its last EVO state, with the manifold states now and its branch's
        pulses) gives the IVC state; its wall temperature is advanced by the engine time since its last
        event; the closed cycle then runs with the injector's actual SOI and fuel. If the cylinder had no
        event for more than ``gas_exchange.stale_cycles`` cycles, a warm-up cycle re-makes its EVO state
        first.

        Parameters
        ----------
        cylinder : int
            Cylinder number 1..6.
        soi_cad : float
            Commanded start of injection, CAD aTDC (-30..10).
        fueled : bool
            False for a motored cycle (e.g. the first cycle or a fuel cut).

        Raises
        ------
        PlantInputError
            If the cylinder number or SOI is out of range.
        """
        n_cyl = self._n_cyl
        if not (isinstance(cylinder, int) and 1 <= cylinder <= n_cyl):
            raise PlantInputError(f"cylinder: expected 1..{n_cyl}, got {cylinder!r}")
        lo, hi, unit = self._soi_range
        try:
            soi = float(soi_cad)
        except (TypeError, ValueError):
            soi = math.nan
        if not (lo <= soi <= hi):  # also rejects NaN
            check_range("soi_cad", soi_cad, lo, hi, unit)  # raises, naming the range
        i = cylinder - 1
        self._fueled[i] = bool(fueled)
        a = self.air
        a.fuel_frac = sum(self._fueled) / n_cyl
        self._update_wall(i)
        m_f = self._fuel_kg(cylinder) if fueled else 0.0
        evo = self._evo_state(i)
        if evo is None:  # warm-up cycle: no recent EVO state of this cylinder
            evo = self._cycle(cylinder, soi, m_f, self._default_evo())[4]
        g, egr, phi, out, evo_next = self._cycle(cylinder, soi, m_f, evo)
        self._evo[i] = (*evo_next, self.time_s, self.gx.blowdown_mass(evo_next[0], evo_next[1], a.p_em))
        self._xr_last[i] = g.x_r
        self._q_wall_w[i] = (g.q_wall_j + out.q_wall_j) * a.n_e / 120.0
        x_r, p_ivc, t_ivc = g.x_r, g.p_ivc_pa, g.t_ivc_k
        fired = out.ca50_cad is not None
        ca50_t = ca50_m = None
        if fired:
            nz = self.noise
            ccv = float(self.rng.normal(0.0, nz.ca50_ccv_std)) if nz.ca50_ccv_std > 0.0 else 0.0
            ca50_t = out.ca50_cad + ccv
            meas = float(self.rng.normal(0.0, nz.ca50_meas_std)) if nz.ca50_meas_std > 0.0 else 0.0
            ca50_m = ca50_t + meas
        soc_t = out.soc_cad if fired else None
        truth = CylinderTruth(egr, x_r, p_ivc * 1e-5, t_ivc, phi, a.n_e, soc_t, ca50_t)
        bd = (out.ca90_cad - out.ca10_cad) if fired else None
        return CombustionResult(cylinder, bool(fueled), fired, soi, ca50_m, out.soc_cad if fired else None,
                                bd, out.imep_bar, out.p_max_bar, truth)

    def snapshot(self) -> tuple[list, ...]:
        """Copy of the per-cylinder memory (EVO states, residuals, walls), for :meth:`restore`."""
        return (self._evo[:], self._xr_last[:], self._t_wall[:], self._t_wall_time[:], self._q_wall_w[:],
                self._fueled[:])

    def restore(self, mem: tuple[list, ...]) -> None:
        """Restore the per-cylinder memory from :meth:`snapshot` (air path and time are not touched)."""
        self._evo, self._xr_last, self._t_wall, self._t_wall_time, self._q_wall_w, self._fueled = (
            m[:] for m in mem)
        self.air.fuel_frac = sum(self._fueled) / self.cfg.geometry.n_cyl

    def soi_for_ca50(self, cylinder: int, ca50_cad: float, lo: float = -20.0, hi: float = 5.0) -> float:
        """SOI (CAD aTDC) giving the true noise-free ``ca50_cad`` now, by bisection (diagnostics/tests).

        Every trial starts from the same per-cylinder memory, which is restored afterwards.
        """
        saved_noise, mem = self.noise, self.snapshot()
        self.noise = NoiseConfig()
        try:
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                self.restore(mem)
                r = self.combust(cylinder, mid, True)
                if r.truth.ca50_cad is not None and r.truth.ca50_cad < ca50_cad:
                    lo = mid
                else:
                    hi = mid
        finally:
            self.noise = saved_noise
            self.restore(mem)
        return 0.5 * (lo + hi)
