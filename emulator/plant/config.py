"""Engine configuration: frozen, typed dataclasses parsed once from YAML (unknown keys rejected).

The default engine file is ``engines/maxxforce13.yaml``; every value is documented there.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from engines import EngineFileError, read_engine_data

from .errors import PlantConfigError

Floats = tuple[float, ...]


@dataclass(frozen=True)
class Geometry:
    """Engine geometry (paper Table 1 / Table 2); lengths in m, angles in CAD aTDC."""

    bore_m: float
    stroke_m: float
    conrod_m: float
    compression_ratio: float
    n_cyl: int
    ivc_cad: float
    evo_cad: float
    ivo_cad: float  #: intake valve opening, CAD aTDC firing (gas-exchange TDC = -360)
    evc_cad: float  #: exhaust valve closing, CAD aTDC firing (gas-exchange TDC = +360)
    firing_order: tuple[int, ...]


@dataclass(frozen=True)
class AirPathParams:
    """Wahlstrom-Eriksson (2011) mean-value air-path parameters (SI units, turbo speed in rad/s)."""

    c_pa: float
    c_va: float
    R_a: float
    gamma_a: float
    c_pe: float
    R_e: float
    gamma_e: float
    gamma_cyl: float
    T_amb: float
    p_amb: float
    V_im: float
    V_em: float
    V_d: float
    q_HV: float
    AFs: float
    X_Oc: float
    c_vol: Floats
    eta_igch: float
    c_fric: Floats
    eta_sc: float
    x_cv: float
    T_w: float
    h_tot: float
    d_pipe: float
    l_pipe: float
    n_pipe: float
    R_c: float
    c_wPsi: Floats
    c_wPhi: Floats
    Q_c: Floats
    eta_cmax: float
    W_copt: float
    pi_copt: float
    c_pi: float
    R_t: float
    BSR_opt: float
    eta_tmmax: float
    c_m: Floats
    w_tlin: float
    c_mlin: float
    A_vgtmax: float
    K_t: float
    c_f1: float
    c_f2: float
    c_vgt1: float
    c_vgt2: float
    J_t: float
    A_egrmax: float
    Pi_egropt: float
    c_egr: Floats
    tau_degr: float
    tau_egr1: float
    tau_egr2: float
    K_egr: float
    tau_dvgt: float
    tau_vgt: float
    egr_area_scale: float  #: x A_egrmax (emulator scaling so 50 % EGR is reachable), -
    vgt_area_scale: float  #: x A_vgtmax (turbine flow capacity scaling), -
    u_vgt_min_pct: float  #: VGT lower limit, % open (W-E: 20)
    w_t_init_rad_s: float  #: turbo speed at start, rad/s
    substep_s: float  #: fixed explicit substep of the air-path integrator, s


@dataclass(frozen=True)
class ChargeTemp:
    """Charge-air cooler, EGR cooler and intake manifold thermal dynamics; test-cell coolant conditioning.

    The charge-air cooler (CAC) and the EGR cooler are each one lumped core (wall) thermal mass between the
    gas and the conditioned coolant; the manifold gas temperature is a first-order lag behind the mixed cooler
    outlets. The coolant temperature follows its command (static inverse of the steady mixing law + PI on the
    T_im error) with a lag.
    """

    cac_gas_eff: float  #: CAC gas-side effectiveness toward the core temperature, -
    cac_core_J_per_K: float  #: CAC core heat capacity (metal + coolant hold-up), J/K
    cac_coolant_W_per_K: float  #: CAC core-to-coolant conductance UA, W/K
    egr_gas_eff: float  #: EGR cooler gas-side effectiveness toward its core (tube wall) temperature, -
    egr_core_J_per_K: float  #: EGR cooler core heat capacity (tubes + coolant hold-up), J/K
    egr_coolant_W_per_K: float  #: EGR cooler core-to-coolant conductance UA, W/K
    manifold_tau_s: float  #: intake manifold gas temperature lag behind the mixed cooler outlets, s
    coolant_K: float  #: nominal conditioned coolant temperature (initial value, centre of the trim range), K
    coolant_tau_s: float  #: coolant temperature lag behind its command (conditioning loop), s
    trim_kp: float  #: proportional gain of the coolant command on the T_im error, K/K
    trim_gain_per_s: float  #: integral trim gain of the coolant command, K per (K s)
    trim_limit_K: float  #: |coolant command - coolant_K| limit, K


@dataclass(frozen=True)
class IntakeMixing:
    """EGR mixer, intake rail and runners: mixing zone, plug-flow transport and runner maldistribution."""

    mixer_volume_m3: float  #: well-mixed zone downstream of the EGR mixer (X_O,im and EGR fraction), m3
    rail_volume_m3: float  #: intake rail from the mixing zone to the last runner (plug flow), m3
    runner_volume_m3: float  #: one runner (plug flow at 1/n_cyl of the intake flow), m3
    runner_position: tuple[int, ...]  #: position of cylinder 1..n on the rail, 1 = nearest the EGR inlet
    near_amp: float  #: near-inlet stratification amplitude (relative EGR offset, nearest +, farthest -), -
    near_ref_flow_m3_s: float  #: intake volume flow at which the stratification amplitude is near_amp, m3/s
    near_flow_exp: float  #: stratification amplitude x (Q_ref / Q)^k (less turbulent dispersion at low flow)
    near_amp_max: float  #: upper limit of the stratification amplitude, -
    jet_amp: float  #: amplitude of the jet-penetration maldistribution (relative EGR offset), -
    jet_pattern: Floats  #: per-cylinder sensitivity to the jet penetration (zero mean, max |.| = 1), -
    jet_J_opt: float  #: EGR/air momentum-flux ratio of complete penetration (best mixing), -
    jet_J_width: float  #: width of the tanh(ln(J/J_opt)/w) penetration law (decades e-base), -
    air_duct_diameter_m: float  #: charge-air duct diameter at the mixer, m
    egr_inlet_diameter_m: float  #: EGR inlet (jet) diameter at the mixer, m


@dataclass(frozen=True)
class SensorParams:
    """ECU sensor dynamics: first-order lags (t63) and flow-dependent plug-flow transport delays."""

    map_tau_s: float  #: MAP sensor element time constant, s
    map_ecu_filter_s: float  #: ECU first-order filter on the MAP signal, s
    maf_tau_s: float  #: hot-film MAF time constant, s
    tim_tau_ref_s: float  #: intake thermocouple time constant at tim_ref_flow_kg_s, s
    tim_ref_flow_kg_s: float  #: intake flow of the reference time constant, kg/s
    tim_flow_exp: float  #: tau x (W_ref / W)^k (forced convection on a cylinder: h ~ Re^0.5)
    tim_tau_min_s: float  #: lower limit of the thermocouple time constant, s
    tim_tau_max_s: float  #: upper limit of the thermocouple time constant, s
    o2_im_t63_s: float  #: intake UEGO response time (63 %), s
    o2_im_transport_m3: float  #: plug volume from the mixing zone to the intake UEGO cell (boss + tube), m3
    o2_em_t63_s: float  #: exhaust UEGO response time (63 %), s
    o2_em_transport_m3: float  #: plug volume from the exhaust manifold to the exhaust UEGO cell, m3


@dataclass(frozen=True)
class AirPathControl:
    """Air-path controller: static W-E feedforward plus decoupled PI feedback with anti-windup.

    The boost (p_im) loop and the EGR-fraction loop produce target offsets (Pa, -) that the inverse Jacobian
    of the static model maps to ln(VGT area) and EGR valve area (see ``airpath_control``).
    """

    boost_kp: float  #: boost loop proportional gain (target offset per unit error), -
    boost_ki_per_s: float  #: boost loop integral gain, 1/s
    boost_int_limit_bar: float  #: |boost integrator| limit, bar
    boost_sched_pr: float  #: boost gains x (boost_sched_pr / (p_em/p_im))^boost_sched_exp above this ...
    boost_sched_exp: float  #: ... steady-state exhaust/intake pressure ratio (turbine near its power limit)
    egr_kp: float  #: EGR loop proportional gain, -
    egr_ki_per_s: float  #: EGR loop integral gain, 1/s
    egr_int_limit: float  #: |EGR integrator| limit, EGR fraction
    pem_limit_ratio: float  #: exhaust-pressure limiter: the boost integrator stops closing the VGT above
    #: this multiple of the feedforward (steady-state) p_em, -
    u_egr_max_pct: float  #: EGR valve command upper limit, % (the W-E f_egr peaks at 80.06 %)
    startup_boost_kp: float  #: boost loop proportional gain from switch-on until the boost first reaches its
    #: target (start-up spool-up mode), -
    startup_boost_ki_per_s: float  #: boost loop integral gain in the start-up mode, 1/s
    ff_filter_s: float  #: first-order prefilter of both targets and both feedforwards, s (0: none)
    vgt_ff_lag_s: float  #: extra first-order lag of the VGT feedforward behind the EGR one, s (0: none)
    boost_lag_s: float  #: extra first-order lag of the boost setpoint (expected turbo response), s (0: none)


@dataclass(frozen=True)
class Valves:
    """Intake/exhaust valves: count, size, smooth cam lift and discharge coefficient vs L/D (curtain area)."""

    intake_count: int
    intake_diameter_m: float
    intake_max_lift_m: float
    exhaust_count: int
    exhaust_diameter_m: float
    exhaust_max_lift_m: float
    lift_shape_exp: float  #: lift = L_max sin(pi x)^k, x = (theta - open)/(close - open), -
    cd_ld: Floats  #: L/D breakpoints of the discharge-coefficient tables, -
    cd_intake: Floats  #: intake C_D (curtain area) at cd_ld, -
    cd_exhaust: Floats  #: exhaust C_D (curtain area) at cd_ld, -


@dataclass(frozen=True)
class GasExchange:
    """Crank-angle resolved gas exchange EVO -> IVC and the exhaust-branch pulse model."""

    gamma: float  #: ratio of specific heats of the cylinder gas during gas exchange, -
    r_gas: float  #: gas constant of the cylinder gas, J/(kg K)
    coarse_cad: float  #: step away from the valve events, CAD
    overlap_cad: float  #: step over IVO-10 .. EVC+10 (valve overlap), CAD
    event_cad: float  #: step over EVO .. EVO+40 (blowdown) and IVC-20 .. IVC, CAD
    woschni_c1: float  #: Woschni gas-velocity coefficient during gas exchange, -
    exhaust_branch: tuple[int, ...]  #: exhaust manifold branch (1, 2) of cylinder 1..n (twin-entry turbine)
    branch_volume_m3: float  #: volume of one exhaust branch, m^3
    blowdown_width_cad: float  #: width of the blowdown mass-flow pulse entering the branch, CAD
    stale_cycles: float  #: a cylinder's last EVO state older than this (cycles) is re-made by a warm-up cycle


@dataclass(frozen=True)
class Walls:
    """Lumped wall temperature per cylinder: C dT_w/dt = Q_wall - (T_w - T_coolant) / R."""

    coolant_K: float
    resistance_K_per_W: float
    capacity_J_per_K: float
    initial_K: float


@dataclass(frozen=True)
class Injection:
    """Common-rail injector: nozzle flow gives the (top-hat) injection rate, duration from the fuel mass."""

    rail_pressure_bar: float  #: rail pressure at the reference fuel mass, bar
    rail_ref_fuel_mg: float  #: reference fuel mass of the rail-pressure map, mg/cycle
    rail_fuel_exp: float  #: rail pressure x (m_f / m_ref)^k (rail-pressure map rising with load), -
    rail_min_bar: float
    rail_max_bar: float
    n_holes: int
    hole_diameter_m: float
    nozzle_cd: float
    fuel_density_kg_m3: float


@dataclass(frozen=True)
class Combustion:
    """Crank-angle model constants: grid, Woschni, ignition delay, mixing-controlled (Chmela-Orthaber)."""

    grid_cad: float
    gamma_motored: float
    gamma_burned: float
    gamma_switch_cad: float
    woschni_c1: float
    woschni_c2: float
    woschni_z_max: float  #: limit of (w + w_combustion)/w in the fired Woschni pass, -
    tau_A_ms: float
    tau_Ea_K: float
    tau_p_exp: float
    tau_phi_exp: float
    tau_o2_exp: float
    burn_grid_cad: float  #: step of the burn grid that starts at SOI, CAD
    c_mod_per_ms: float  #: Chmela-Orthaber mixing-rate constant C_mod, 1/ms
    c_rate_s: float  #: Chmela-Orthaber C_rate (multiplies sqrt(k) / V^(1/3)), s
    c_turb: float  #: fraction of the injection kinetic energy that feeds turbulence, -
    c_diss_per_ms: float  #: dissipation rate of the injection turbulence, 1/ms
    mix_air_ratio: float  #: lambda_diff L_st: air mass entrained per fuel mass in the spray, -
    lst_o2_exp: float  #: L_st of the diluted charge ~ (x_O2,ref / x_O2)^k (1: stoichiometric gas need), -
    o2_ref: float  #: reference O2 mass fraction of the mixing rate (x_O2 / o2_ref)^o2_rate_exp, -
    o2_rate_exp: float
    p_ref_pa: float  #: reference IVC pressure of the charge-density factor (p_IVC/p_ref)^p_exp
    p_exp: float  #: boost (charge density) effect on the spray mixing rate, -
    premix_prep_frac: float  #: b: the premixed pool is prepared at b x the mixing rate (0 < b <= 1), -
    premix_dur_cad: float  #: premixed burn duration (Wiebe, 99.9 %), CAD
    premix_wiebe_m: float  #: premixed Wiebe shape m, -
    comb_eff: float
    lhv_J_per_kg: float


@dataclass(frozen=True)
class Cylinders:
    """Per-cylinder spread (index 0 = cylinder 1), see the reference notes for the sizing."""

    fuel_rel_offset: Floats  #: injector fuel delivery drift, -
    soi_offset_cad: Floats  #: injector hydraulic timing offset (actual - commanded SOI), CAD
    intake_cd_rel_offset: Floats  #: intake port/runner flow-coefficient difference, -
    pulse_rel_gain: Floats  #: exhaust-branch pulse seen at the valve (runner length/junction), relative, -
    coolant_offset_K: Floats  #: coolant temperature at the cylinder's jacket minus walls.coolant_K, K


@dataclass(frozen=True)
class TruthStates:
    """Paper Table 5 constants used to define the true states x1, x2 (Eqs. 14, 17, 18)."""

    c12: float
    c17: float


@dataclass(frozen=True)
class EngineConfig:
    """Complete plant configuration."""

    name: str
    geometry: Geometry
    airpath: AirPathParams
    charge_temp: ChargeTemp
    intake_mixing: IntakeMixing
    sensors: SensorParams
    airpath_control: AirPathControl
    valves: Valves
    gas_exchange: GasExchange
    walls: Walls
    injection: Injection
    combustion: Combustion
    cylinders: Cylinders
    truth_states: TruthStates


def _convert(tp: Any, value: Any, where: str) -> Any:
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, where)
    origin = typing.get_origin(tp)
    try:
        if origin is tuple:
            (elem, *_rest) = typing.get_args(tp)
            if not isinstance(value, list | tuple):
                raise TypeError("expected a list")
            return tuple(_convert(elem, v, f"{where}[{i}]") for i, v in enumerate(value))
        if tp is int:
            if isinstance(value, bool) or int(value) != value:
                raise TypeError("expected an integer")
            return int(value)
        if tp is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise TypeError("expected a number")
            return float(value)
        if tp is str:
            return str(value)
    except (TypeError, ValueError) as exc:
        raise PlantConfigError(f"{where}: {exc}, got {value!r}") from exc
    raise PlantConfigError(f"{where}: unsupported type {tp!r}")  # pragma: no cover


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise PlantConfigError(f"{where or 'config'}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise PlantConfigError(
            f"{where or 'config'}: unknown key(s) {unknown}; allowed keys: {', '.join(names)}"
        )
    missing = [n for n in names if n not in data]
    if missing:
        raise PlantConfigError(f"{where or 'config'}: missing key(s) {missing}")
    kw = {n: _convert(hints[n], data[n], f"{where}.{n}" if where else n) for n in names}
    return cls(**kw)


def _validate(cfg: EngineConfig) -> None:
    n = cfg.geometry.n_cyl
    for fld in dataclasses.fields(Cylinders):
        vals = getattr(cfg.cylinders, fld.name)
        if len(vals) != n:
            raise PlantConfigError(f"cylinders.{fld.name}: expected {n} values, got {len(vals)}")
    if sorted(cfg.geometry.firing_order) != list(range(1, n + 1)):
        raise PlantConfigError(f"geometry.firing_order: expected a permutation of 1..{n}")
    _validate_airpath(cfg)
    _validate_cylinder(cfg)


def _validate_cylinder(cfg: EngineConfig) -> None:
    """Range checks of the geometry, valve, gas-exchange, wall, injection and combustion sections."""
    g, v, x, w, j, c = cfg.geometry, cfg.valves, cfg.gas_exchange, cfg.walls, cfg.injection, cfg.combustion
    if not (g.compression_ratio > 1.0 and g.conrod_m > g.stroke_m / 2.0 > 0.0 and g.bore_m > 0.0):
        raise PlantConfigError("geometry: expected compression_ratio > 1, conrod > stroke/2 > 0, bore > 0")
    if not (-720.0 < g.ivo_cad < g.ivc_cad < 0.0 < g.evo_cad < g.evc_cad < g.ivc_cad + 720.0
            and g.evo_cad < g.ivo_cad + 720.0):
        raise PlantConfigError("geometry: expected ivo < ivc < 0 < evo < evc < ivc + 720, evo < ivo + 720")
    for name in ("intake_diameter_m", "intake_max_lift_m", "exhaust_diameter_m", "exhaust_max_lift_m",
                 "lift_shape_exp"):
        if not getattr(v, name) > 0.0:
            raise PlantConfigError(f"valves.{name}: expected > 0")
    if v.intake_count < 1 or v.exhaust_count < 1:
        raise PlantConfigError("valves: expected at least one intake and one exhaust valve")
    if not (len(v.cd_ld) == len(v.cd_intake) == len(v.cd_exhaust) >= 2) or list(v.cd_ld) != sorted(v.cd_ld):
        raise PlantConfigError("valves.cd_*: expected equal-length tables (>= 2) with ascending cd_ld")
    if not all(0.0 < cd <= 1.0 for cd in v.cd_intake + v.cd_exhaust):
        raise PlantConfigError("valves.cd_intake/cd_exhaust: expected 0..1")
    if not 1.0 < x.gamma < 1.67 or not x.r_gas > 0.0:
        raise PlantConfigError("gas_exchange.gamma/r_gas: expected 1..1.67 and > 0")
    if not (0.0 < x.overlap_cad <= x.coarse_cad <= 20.0 and 0.0 < x.event_cad <= x.coarse_cad):
        raise PlantConfigError("gas_exchange: expected 0 < overlap_cad, event_cad <= coarse_cad <= 20 CAD")
    if len(x.exhaust_branch) != g.n_cyl or not set(x.exhaust_branch) <= {1, 2}:
        raise PlantConfigError(f"gas_exchange.exhaust_branch: expected {g.n_cyl} values of 1 or 2")
    for name in ("branch_volume_m3", "blowdown_width_cad", "stale_cycles"):
        if not getattr(x, name) > 0.0:
            raise PlantConfigError(f"gas_exchange.{name}: expected > 0")
    if not min(w.resistance_K_per_W, w.capacity_J_per_K, w.coolant_K, w.initial_K) > 0.0:
        raise PlantConfigError("walls: expected positive resistance, capacity and temperatures")
    if not (300.0 < j.rail_min_bar <= j.rail_pressure_bar <= j.rail_max_bar and j.rail_ref_fuel_mg > 0.0
            and j.n_holes >= 1 and j.hole_diameter_m > 0.0
            and 0.0 < j.nozzle_cd <= 1.0 and j.fuel_density_kg_m3 > 0.0):
        raise PlantConfigError("injection: expected rail > 300 bar, >= 1 hole, diameter > 0, 0 < C_d <= 1")
    for name in ("grid_cad", "burn_grid_cad", "c_mod_per_ms", "c_diss_per_ms", "premix_dur_cad", "o2_ref",
                 "p_ref_pa",
                 "lhv_J_per_kg"):
        if not getattr(c, name) > 0.0:
            raise PlantConfigError(f"combustion.{name}: expected > 0")
    if not c.woschni_z_max >= 1.0:
        raise PlantConfigError("combustion.woschni_z_max: expected >= 1")
    if not 0.0 < c.comb_eff <= 1.0:
        raise PlantConfigError("combustion.comb_eff: expected 0..1")
    if not 0.0 < c.premix_prep_frac <= 1.0:
        raise PlantConfigError("combustion.premix_prep_frac: expected 0 < b <= 1 (CA50 monotonic in SOC)")


def _validate_airpath(cfg: EngineConfig) -> None:
    """Range checks of the air-path, charge-temperature and air-path-control sections."""
    a, c, t = cfg.airpath, cfg.airpath_control, cfg.charge_temp
    if not 0.0 < a.substep_s <= 0.005:
        raise PlantConfigError("airpath.substep_s: expected 0..0.005 s")
    positive = ("p_amb", "T_amb", "V_im", "V_em", "V_d", "J_t", "A_egrmax", "A_vgtmax", "R_c", "R_t",
                "tau_egr1", "tau_egr2", "tau_vgt", "egr_area_scale", "vgt_area_scale", "w_t_init_rad_s")
    for name in positive:
        if not getattr(a, name) > 0.0:
            raise PlantConfigError(f"airpath.{name}: expected > 0, got {getattr(a, name)!r}")
    for name in ("tau_degr", "tau_dvgt"):
        if not 0.0 <= getattr(a, name) <= 1.0:
            raise PlantConfigError(f"airpath.{name}: expected 0..1 s, got {getattr(a, name)!r}")
    if not 0.0 < a.Pi_egropt < 1.0:
        raise PlantConfigError("airpath.Pi_egropt: expected 0..1")
    if not 0.0 <= a.u_vgt_min_pct < 100.0:
        raise PlantConfigError("airpath.u_vgt_min_pct: expected 0..100 %")
    for name, n in (("c_vol", 3), ("c_fric", 3), ("c_wPsi", 3), ("c_wPhi", 3), ("Q_c", 4), ("c_m", 3),
                    ("c_egr", 3)):
        if len(getattr(a, name)) != n:
            raise PlantConfigError(f"airpath.{name}: expected {n} values")
    if not a.c_egr[0] < 0.0:
        raise PlantConfigError("airpath.c_egr[0]: expected < 0 (f_egr is a downward parabola)")
    if not c.boost_sched_pr > 0.0:
        raise PlantConfigError("airpath_control.boost_sched_pr: expected > 0")
    if not c.pem_limit_ratio > 1.0:
        raise PlantConfigError("airpath_control.pem_limit_ratio: expected > 1")
    if not 0.0 < c.u_egr_max_pct <= 100.0:
        raise PlantConfigError("airpath_control.u_egr_max_pct: expected 0..100 %")
    for name in ("ff_filter_s", "vgt_ff_lag_s", "boost_lag_s", "boost_kp", "boost_ki_per_s",
                 "startup_boost_kp", "startup_boost_ki_per_s", "boost_int_limit_bar", "egr_kp",
                 "egr_ki_per_s", "egr_int_limit"):
        if not getattr(c, name) >= 0.0:
            raise PlantConfigError(f"airpath_control.{name}: expected >= 0, got {getattr(c, name)!r}")
    for name in ("cac_core_J_per_K", "cac_coolant_W_per_K", "egr_core_J_per_K", "egr_coolant_W_per_K",
                 "manifold_tau_s", "coolant_K", "coolant_tau_s"):
        if not getattr(t, name) > 0.0:
            raise PlantConfigError(f"charge_temp.{name}: expected > 0, got {getattr(t, name)!r}")
    for name in ("cac_gas_eff", "egr_gas_eff"):
        if not 0.0 <= getattr(t, name) <= 1.0:
            raise PlantConfigError(f"charge_temp.{name}: expected 0..1")
    for name in ("trim_kp", "trim_gain_per_s", "trim_limit_K"):
        if not getattr(t, name) >= 0.0:
            raise PlantConfigError(f"charge_temp.{name}: expected >= 0, got {getattr(t, name)!r}")
    _validate_mixing_sensors(cfg)


def _validate_mixing_sensors(cfg: EngineConfig) -> None:
    """Range checks of the intake-mixing and sensor sections."""
    m, s, n = cfg.intake_mixing, cfg.sensors, cfg.geometry.n_cyl
    for name in ("mixer_volume_m3", "rail_volume_m3", "near_ref_flow_m3_s", "jet_J_opt", "jet_J_width",
                 "air_duct_diameter_m", "egr_inlet_diameter_m"):
        if not getattr(m, name) > 0.0:
            raise PlantConfigError(f"intake_mixing.{name}: expected > 0, got {getattr(m, name)!r}")
    for name in ("runner_volume_m3", "near_amp", "near_flow_exp", "near_amp_max", "jet_amp"):
        if not getattr(m, name) >= 0.0:
            raise PlantConfigError(f"intake_mixing.{name}: expected >= 0, got {getattr(m, name)!r}")
    if sorted(m.runner_position) != list(range(1, n + 1)):
        raise PlantConfigError(f"intake_mixing.runner_position: expected a permutation of 1..{n}")
    if len(m.jet_pattern) != n:
        raise PlantConfigError(f"intake_mixing.jet_pattern: expected {n} values, got {len(m.jet_pattern)}")
    if abs(sum(m.jet_pattern)) > 1e-6 or max(abs(v) for v in m.jet_pattern) > 1.0 + 1e-9:
        raise PlantConfigError("intake_mixing.jet_pattern: expected zero mean and |values| <= 1 (the runner "
                               "mean must equal the manifold EGR fraction)")
    if m.near_amp_max + m.jet_amp >= 0.9:
        raise PlantConfigError("intake_mixing: near_amp_max + jet_amp expected < 0.9")
    for name in ("map_tau_s", "map_ecu_filter_s", "maf_tau_s", "tim_tau_ref_s", "tim_ref_flow_kg_s",
                 "tim_tau_min_s", "tim_tau_max_s", "o2_im_t63_s", "o2_em_t63_s"):
        if not getattr(s, name) > 0.0:
            raise PlantConfigError(f"sensors.{name}: expected > 0 s, got {getattr(s, name)!r}")
    for name in ("tim_flow_exp", "o2_im_transport_m3", "o2_em_transport_m3"):
        if not getattr(s, name) >= 0.0:
            raise PlantConfigError(f"sensors.{name}: expected >= 0, got {getattr(s, name)!r}")
    if not s.tim_tau_min_s <= s.tim_tau_max_s:
        raise PlantConfigError("sensors.tim_tau_min_s: expected <= tim_tau_max_s")


def parse_engine_config(data: Any) -> EngineConfig:
    """Build an :class:`EngineConfig` from a parsed YAML mapping.

    Raises
    ------
    PlantConfigError
        On unknown, missing or ill-typed keys.
    """
    cfg = _build(EngineConfig, data, "")
    _validate(cfg)
    return cfg


def load_engine_config(engine: str | Path | None = None) -> EngineConfig:
    """Load the plant configuration of an engine.

    Parameters
    ----------
    engine : str or Path or None
        A shipped engine's name (``engines/``), or a path to an engine file or variant; ``None``
        loads the default engine (``engines/maxxforce13.yaml``). The file's ``ecu:`` section is
        the ECU's (``emulator.config.load_engine_file`` reads both).

    Returns
    -------
    EngineConfig

    Raises
    ------
    PlantConfigError
        On a missing file, bad YAML, unknown, missing or ill-typed keys (the message names the file).
    """
    try:
        source, data = read_engine_data(engine)
    except EngineFileError as exc:
        raise PlantConfigError(str(exc)) from None
    data.pop("ecu", None)
    try:
        return parse_engine_config(data)
    except PlantConfigError as exc:
        raise PlantConfigError(f"{source}: {exc}") from None
