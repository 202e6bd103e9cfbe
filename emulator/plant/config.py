"""Engine configuration: frozen, typed dataclasses parsed once from YAML (unknown keys rejected).

The default engine file is ``engines/maxxforce13.yaml``; every value is documented there. Every key
is required. Each field's allowed range is declared next to it with :func:`common.config.param`
(unit in its unit string); rules between fields are the ``validate`` hooks, those that need the
number of cylinders are :meth:`EngineConfig.validate`. A bad value is one line
``"<file>: <section>.<key>: expected <range>, got <value>"`` raised as :class:`PlantConfigError`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.config import Invalid, check_text, load, param
from common.text import excerpt
from engines import EngineFileError, read_engine_data

from .envelope import Envelope
from .errors import PlantConfigError

Floats = tuple[float, ...]


def _order(key: str, value: float, op: str, ref: str, ref_value: float, unit: str = "") -> None:
    """:class:`Invalid` ``"<key>: expected <op> <ref> (<ref_value> <unit>), got <value>"`` unless it holds."""
    holds = {"<": value < ref_value, "<=": value <= ref_value, ">": value > ref_value}[op]
    if not holds:
        unit = f" {unit}" if unit else ""
        raise Invalid(key, f"expected {op} {ref} ({ref_value:g}{unit}), got {value:g}")


@dataclass(frozen=True)
class Geometry:
    """Engine geometry (paper Table 1 / Table 2); lengths in m, angles in CAD aTDC."""

    bore_m: float = param(0.0, 0.5, "m", lo_open=True)
    stroke_m: float = param(0.0, 0.5, "m", lo_open=True)
    conrod_m: float = param(0.0, 1.5, "m", lo_open=True)  #: > stroke_m / 2 (validate)
    compression_ratio: float = param(1.0, 30.0, lo_open=True)
    n_cyl: int = param(1, 16)
    ivc_cad: float = param(-720.0, 0.0, "CAD", lo_open=True, hi_open=True)
    evo_cad: float = param(0.0, 720.0, "CAD", lo_open=True, hi_open=True)
    #: intake valve opening, CAD aTDC firing (gas-exchange TDC = -360)
    ivo_cad: float = param(-720.0, 0.0, "CAD", lo_open=True, hi_open=True)
    #: exhaust valve closing, CAD aTDC firing (gas-exchange TDC = +360)
    evc_cad: float = param(0.0, 720.0, "CAD", lo_open=True, hi_open=True)
    firing_order: tuple[int, ...] = param(1, 16)  #: a permutation of 1..n_cyl (EngineConfig.validate)

    def validate(self) -> None:
        """Crank-slider and valve-event order: ivo < ivc < 0 < evo < evc < ivc + 720, evo < ivo + 720."""
        _order("conrod_m", self.conrod_m, ">", "stroke_m / 2", self.stroke_m / 2.0, "m")
        _order("ivc_cad", self.ivc_cad, ">", "ivo_cad", self.ivo_cad, "CAD")
        _order("evc_cad", self.evc_cad, ">", "evo_cad", self.evo_cad, "CAD")
        _order("evc_cad", self.evc_cad, "<", "ivc_cad + 720", self.ivc_cad + 720.0, "CAD")
        _order("evo_cad", self.evo_cad, "<", "ivo_cad + 720", self.ivo_cad + 720.0, "CAD")


@dataclass(frozen=True)
class AirPathParams:
    """Wahlstrom-Eriksson (2011) mean-value air-path parameters (SI units, turbo speed in rad/s).

    Ranges: physical limits (specific heats, gas constants, efficiencies, ambient conditions) and, for
    the fitted map coefficients, about two orders of magnitude around the W-E values; a combination
    the plant cannot run is refused before any bus opens by the emulator's dry run
    (``emulator.__main__.prepare``).
    """

    c_pa: float = param(950.0, 1100.0, "J/(kg K)")  #: air, 300-600 K: 1005-1050
    c_va: float = param(680.0, 820.0, "J/(kg K)")
    R_a: float = param(280.0, 295.0, "J/(kg K)")  #: air: 287
    gamma_a: float = param(1.3, 1.45)  #: = c_pa / c_va (validate)
    c_pe: float = param(1000.0, 1400.0, "J/(kg K)")  #: exhaust gas, 500-1000 K
    R_e: float = param(280.0, 295.0, "J/(kg K)")
    gamma_e: float = param(1.2, 1.4)
    gamma_cyl: float = param(1.2, 1.45)
    T_amb: float = param(200.0, 350.0, "K")
    p_amb: float = param(5.0e4, 1.2e5, "Pa")
    V_im: float = param(0.0, 0.5, "m3", lo_open=True)
    V_em: float = param(0.0, 0.5, "m3", lo_open=True)
    V_d: float = param(0.0, 0.1, "m3", lo_open=True)
    q_HV: float = param(1.0e7, 1.0e8, "J/kg")
    AFs: float = param(1.0, 100.0)
    X_Oc: float = param(0.05, 0.5, "fraction")
    c_vol: Floats = param(-10.0, 10.0, length=3)
    eta_igch: float = param(0.0, 1.0, lo_open=True)
    c_fric: Floats = param(-10.0, 10.0, length=3)
    eta_sc: float = param(0.0, 2.0, lo_open=True)
    x_cv: float = param(0.0, 1.0, "fraction")
    T_w: float = param(250.0, 600.0, "K")
    h_tot: float = param(0.0, 1000.0, "W/(m2 K)")
    d_pipe: float = param(0.0, 1.0, "m", lo_open=True)
    l_pipe: float = param(0.0, 10.0, "m", lo_open=True)
    n_pipe: float = param(0.0, 16.0, lo_open=True)
    R_c: float = param(0.0, 1.0, "m", lo_open=True)
    c_wPsi: Floats = param(-1000.0, 1000.0, length=3)
    c_wPhi: Floats = param(-1000.0, 1000.0, length=3)
    Q_c: Floats = param(-100.0, 100.0, length=4)
    eta_cmax: float = param(0.0, 1.0, lo_open=True)
    W_copt: float = param(0.0, 10.0, "kg/s", lo_open=True)
    pi_copt: float = param(0.0, 10.0, lo_open=True)
    c_pi: float = param(0.0, 10.0, lo_open=True)
    R_t: float = param(0.0, 1.0, "m", lo_open=True)
    BSR_opt: float = param(0.0, 5.0, lo_open=True)
    eta_tmmax: float = param(0.0, 1.0, lo_open=True)
    c_m: Floats = param(-1.0e5, 1.0e5, length=3)
    w_tlin: float = param(0.0, 2.0e4, "rad/s", lo_open=True)
    c_mlin: float = param(0.0, 10.0, lo_open=True)
    A_vgtmax: float = param(0.0, 0.01, "m2", lo_open=True)
    K_t: float = param(0.0, 100.0, lo_open=True)
    c_f1: float = param(-100.0, 100.0)
    c_f2: float = param(-100.0, 100.0)
    c_vgt1: float = param(0.0, 1.0e4, lo_open=True)
    c_vgt2: float = param(0.0, 1.0e4, lo_open=True)
    J_t: float = param(0.0, 1.0, "kg m2", lo_open=True)
    A_egrmax: float = param(0.0, 0.01, "m2", lo_open=True)
    Pi_egropt: float = param(0.0, 1.0, lo_open=True, hi_open=True)
    c_egr: Floats = param(-10.0, 10.0, length=3)  #: c_egr[0] < 0 (validate)
    tau_degr: float = param(0.0, 1.0, "s")
    tau_egr1: float = param(0.0, 10.0, "s", lo_open=True)
    tau_egr2: float = param(0.0, 10.0, "s", lo_open=True)
    K_egr: float = param(0.0, 100.0, lo_open=True)
    tau_dvgt: float = param(0.0, 1.0, "s")
    tau_vgt: float = param(0.0, 10.0, "s", lo_open=True)
    egr_area_scale: float = param(0.0, 10.0, lo_open=True)  #: x A_egrmax (so 50 % EGR is reachable), -
    vgt_area_scale: float = param(0.0, 10.0, lo_open=True)  #: x A_vgtmax (turbine flow capacity scaling), -
    u_vgt_min_pct: float = param(0.0, 100.0, "%", hi_open=True)  #: VGT lower limit, % open (W-E: 20)
    w_t_init_rad_s: float = param(0.0, 2.0e4, "rad/s", lo_open=True)  #: turbo speed at start, rad/s
    substep_s: float = param(0.0, 0.005, "s", lo_open=True)  #: fixed explicit substep of the integrator, s

    def validate(self) -> None:
        """The air's gas constant and gamma are its specific heats' (within 2 %); f_egr is a downward
        parabola; the friction fit's linear part starts above its quadratic's vertex."""
        for key, value, expected, name in (("gamma_a", self.gamma_a, self.c_pa / self.c_va, "c_pa / c_va"),
                                           ("R_a", self.R_a, self.c_pa - self.c_va, "c_pa - c_va")):
            if not abs(value / expected - 1.0) <= 0.02:
                raise Invalid(key, f"expected {name} = {expected:g} within 2 %, got {value:g}")
        if not self.c_egr[0] < 0.0:
            raise Invalid("c_egr[0]", f"expected < 0 (f_egr is a downward parabola), got {self.c_egr[0]:g}")
        _order("w_tlin", self.w_tlin, ">", "c_m[1]", self.c_m[1], "rad/s")  # the friction fit's linear part


@dataclass(frozen=True)
class ChargeTemp:
    """Charge-air cooler, EGR cooler and intake manifold thermal dynamics; test-cell coolant conditioning.

    The charge-air cooler (CAC) and the EGR cooler are each one lumped core (wall) thermal mass between the
    gas and the conditioned coolant; the manifold gas temperature is a first-order lag behind the mixed cooler
    outlets. The coolant temperature follows its command (static inverse of the steady mixing law + PI on the
    T_im error) with a lag.
    """

    cac_gas_eff: float = param(0.0, 1.0)  #: CAC gas-side effectiveness toward the core temperature, -
    #: CAC core heat capacity (metal + coolant hold-up), J/K
    cac_core_J_per_K: float = param(0.0, 1e6, "J/K", lo_open=True)
    cac_coolant_W_per_K: float = param(0.0, 1e6, "W/K", lo_open=True)  #: CAC core-to-coolant conductance UA
    egr_gas_eff: float = param(0.0, 1.0)  #: EGR cooler gas-side effectiveness toward its core (tube wall), -
    #: EGR cooler core heat capacity (tubes + coolant hold-up), J/K
    egr_core_J_per_K: float = param(0.0, 1e6, "J/K", lo_open=True)
    egr_coolant_W_per_K: float = param(0.0, 1e6, "W/K", lo_open=True)  #: EGR core-to-coolant conductance UA
    #: intake manifold gas temperature lag behind the mixed cooler outlets, s
    manifold_tau_s: float = param(0.0, 60.0, "s", lo_open=True)
    #: nominal conditioned coolant temperature (initial value, centre of the trim range), K
    coolant_K: float = param(230.0, 420.0, "K")
    #: coolant temperature lag behind its command (conditioning loop), s
    coolant_tau_s: float = param(0.0, 600.0, "s", lo_open=True)
    trim_kp: float = param(0.0, 100.0, "K/K")  #: proportional gain of the coolant command on the T_im error
    trim_gain_per_s: float = param(0.0, 100.0, "1/s")  #: integral trim gain of the coolant command, K/(K s)
    trim_limit_K: float = param(0.0, 200.0, "K")  #: |coolant command - coolant_K| limit, K


@dataclass(frozen=True)
class IntakeMixing:
    """EGR mixer, intake rail and runners: mixing zone, plug-flow transport and runner maldistribution."""

    #: well-mixed zone downstream of the EGR mixer (X_O,im and EGR fraction), m3
    mixer_volume_m3: float = param(0.0, 0.1, "m3", lo_open=True)
    #: intake rail from the mixing zone to the last runner (plug flow), m3
    rail_volume_m3: float = param(0.0, 0.1, "m3", lo_open=True)
    runner_volume_m3: float = param(0.0, 0.01, "m3")  #: one runner (plug flow at 1/n_cyl of the flow), m3
    #: position of cylinder 1..n on the rail, 1 = nearest the EGR inlet (a permutation of 1..n_cyl)
    runner_position: tuple[int, ...] = param(1, 16)
    #: near-inlet stratification amplitude (relative EGR offset, nearest +, farthest -), -
    near_amp: float = param(0.0, 0.9)
    #: intake volume flow at which the stratification amplitude is near_amp, m3/s
    near_ref_flow_m3_s: float = param(0.0, 10.0, "m3/s", lo_open=True)
    #: stratification amplitude x (Q_ref / Q)^k (less turbulent dispersion at low flow)
    near_flow_exp: float = param(0.0, 3.0)
    near_amp_max: float = param(0.0, 0.9)  #: upper limit of the stratification amplitude, -
    jet_amp: float = param(0.0, 0.9)  #: amplitude of the jet-penetration maldistribution (relative EGR), -
    #: per-cylinder sensitivity to the jet penetration (zero mean, max |.| = 1), -
    jet_pattern: Floats = param(-1.0, 1.0)
    #: EGR/air momentum-flux ratio of complete penetration (best mixing), -
    jet_J_opt: float = param(0.0, 1000.0, lo_open=True)
    #: width of the tanh(ln(J/J_opt)/w) penetration law (decades e-base), -
    jet_J_width: float = param(0.0, 10.0, lo_open=True)
    air_duct_diameter_m: float = param(0.0, 0.5, "m", lo_open=True)  #: charge-air duct diameter at the mixer
    egr_inlet_diameter_m: float = param(0.0, 0.5, "m", lo_open=True)  #: EGR inlet (jet) diameter at the mixer

    def validate(self) -> None:
        """The runner mean equals the manifold EGR fraction; every runner keeps some EGR."""
        if abs(sum(self.jet_pattern)) > 1e-6:
            raise Invalid("jet_pattern", "expected zero mean (the runner mean must equal the manifold EGR "
                                         f"fraction), got {excerpt(list(self.jet_pattern))}")  # fmt: skip
        if not self.near_amp_max + self.jet_amp < 0.9:
            problem = f"expected near_amp_max + jet_amp < 0.9, got {self.near_amp_max:g} + {self.jet_amp:g}"
            raise Invalid("jet_amp", problem)


@dataclass(frozen=True)
class SensorParams:
    """ECU sensor dynamics: first-order lags (t63) and flow-dependent plug-flow transport delays."""

    map_tau_s: float = param(0.0, 1.0, "s", lo_open=True)  #: MAP sensor element time constant, s
    map_ecu_filter_s: float = param(0.0, 1.0, "s", lo_open=True)  #: ECU first-order filter on the MAP signal
    maf_tau_s: float = param(0.0, 1.0, "s", lo_open=True)  #: hot-film MAF time constant, s
    #: intake thermocouple time constant at tim_ref_flow_kg_s, s
    tim_tau_ref_s: float = param(0.0, 60.0, "s", lo_open=True)
    #: intake flow of the reference time constant, kg/s
    tim_ref_flow_kg_s: float = param(0.0, 10.0, "kg/s", lo_open=True)
    #: tau x (W_ref / W)^k (forced convection on a cylinder: h ~ Re^0.5)
    tim_flow_exp: float = param(0.0, 2.0)
    tim_tau_min_s: float = param(0.0, 60.0, "s", lo_open=True)  #: lower limit of the thermocouple tau, s
    tim_tau_max_s: float = param(0.0, 60.0, "s", lo_open=True)  #: upper limit of the thermocouple tau, s
    o2_im_t63_s: float = param(0.0, 5.0, "s", lo_open=True)  #: intake UEGO response time (63 %), s
    #: plug volume from the mixing zone to the intake UEGO cell (boss + tube), m3
    o2_im_transport_m3: float = param(0.0, 0.1, "m3")
    o2_em_t63_s: float = param(0.0, 5.0, "s", lo_open=True)  #: exhaust UEGO response time (63 %), s
    #: plug volume from the exhaust manifold to the exhaust UEGO cell, m3
    o2_em_transport_m3: float = param(0.0, 0.1, "m3")
    #: exhaust manifold pressure sensor (SPN 1209): element + snubber + ECU filter time constant, s
    pem_tau_s: float = param(0.0, 1.0, "s", lo_open=True)

    def validate(self) -> None:
        """The thermocouple's time-constant limits are in order."""
        _order("tim_tau_min_s", self.tim_tau_min_s, "<=", "tim_tau_max_s", self.tim_tau_max_s, "s")


@dataclass(frozen=True)
class AirPathControl:
    """Air-path controller: static W-E feedforward plus decoupled PI feedback with anti-windup.

    The boost (p_im) loop and the EGR-fraction loop produce target offsets (Pa, -) that the inverse Jacobian
    of the static model maps to ln(VGT area) and EGR valve area (see ``airpath_control``).
    """

    boost_kp: float = param(0.0, 100.0)  #: boost loop proportional gain (target offset per unit error), -
    boost_ki_per_s: float = param(0.0, 1000.0, "1/s")  #: boost loop integral gain, 1/s
    boost_int_limit_bar: float = param(0.0, 10.0, "bar")  #: |boost integrator| limit, bar
    #: boost gains x (boost_sched_pr / (p_em/p_im))^boost_sched_exp above this steady-state
    #: exhaust/intake pressure ratio (turbine near its power limit), -
    boost_sched_pr: float = param(0.0, 10.0, lo_open=True)
    boost_sched_exp: float = param(0.0, 20.0)  #: exponent of the boost gain schedule, -
    egr_kp: float = param(0.0, 100.0)  #: EGR loop proportional gain, -
    egr_ki_per_s: float = param(0.0, 1000.0, "1/s")  #: EGR loop integral gain, 1/s
    egr_int_limit: float = param(0.0, 1.0)  #: |EGR integrator| limit, EGR fraction
    #: exhaust-pressure limiter: the boost integrator stops closing the VGT above
    #: this multiple of the feedforward (steady-state) p_em, -
    pem_limit_ratio: float = param(1.0, 10.0, lo_open=True)
    #: EGR valve command upper limit, % (the W-E f_egr peaks at 80.06 %)
    u_egr_max_pct: float = param(0.0, 100.0, "%", lo_open=True)
    #: boost loop proportional gain from switch-on until the boost first reaches its
    #: target (start-up spool-up mode), -
    startup_boost_kp: float = param(0.0, 100.0)
    #: boost loop integral gain in the start-up mode
    startup_boost_ki_per_s: float = param(0.0, 1000.0, "1/s")
    #: first-order prefilter of both targets and both feedforwards, s (0: none)
    ff_filter_s: float = param(0.0, 60.0, "s")
    #: extra first-order lag of the VGT feedforward behind the EGR one, s (0: none)
    vgt_ff_lag_s: float = param(0.0, 60.0, "s")
    #: extra first-order lag of the boost setpoint (expected turbo response), s (0: none)
    boost_lag_s: float = param(0.0, 60.0, "s")


@dataclass(frozen=True)
class Valves:
    """Intake/exhaust valves: count, size, smooth cam lift and discharge coefficient vs L/D (curtain area)."""

    intake_count: int = param(1, 4)
    intake_diameter_m: float = param(0.0, 0.2, "m", lo_open=True)
    intake_max_lift_m: float = param(0.0, 0.05, "m", lo_open=True)
    exhaust_count: int = param(1, 4)
    exhaust_diameter_m: float = param(0.0, 0.2, "m", lo_open=True)
    exhaust_max_lift_m: float = param(0.0, 0.05, "m", lo_open=True)
    #: lift = L_max sin(pi x)^k, x = (theta - open)/(close - open), -
    lift_shape_exp: float = param(0.0, 10.0, lo_open=True)
    cd_ld: Floats = param(0.0, 1.0, length=(2, 100))  #: L/D breakpoints of the C_D tables (ascending), -
    cd_intake: Floats = param(0.0, 1.0, lo_open=True)  #: intake C_D (curtain area) at cd_ld, -
    cd_exhaust: Floats = param(0.0, 1.0, lo_open=True)  #: exhaust C_D (curtain area) at cd_ld, -

    def validate(self) -> None:
        """Ascending L/D axis; one C_D per breakpoint."""
        if list(self.cd_ld) != sorted(self.cd_ld):
            raise Invalid("cd_ld", f"expected ascending L/D breakpoints, got {excerpt(list(self.cd_ld))}")
        for name in ("cd_intake", "cd_exhaust"):
            table = getattr(self, name)
            if len(table) != len(self.cd_ld):
                raise Invalid(name, f"expected {len(self.cd_ld)} values (one per cd_ld), got {len(table)}")


@dataclass(frozen=True)
class GasExchange:
    """Crank-angle resolved gas exchange EVO -> IVC and the exhaust-branch pulse model."""

    #: ratio of specific heats of the cylinder gas during gas exchange, -
    gamma: float = param(1.0, 1.67, lo_open=True, hi_open=True)
    r_gas: float = param(200.0, 400.0, "J/(kg K)")  #: gas constant of the cylinder gas, J/(kg K)
    coarse_cad: float = param(0.0, 20.0, "CAD", lo_open=True)  #: step away from the valve events, CAD
    #: step over IVO-10 .. EVC+10 (valve overlap), <= coarse_cad, CAD
    overlap_cad: float = param(0.0, 20.0, "CAD", lo_open=True)
    #: step over EVO .. EVO+40 (blowdown) and IVC-20 .. IVC, <= coarse_cad, CAD
    event_cad: float = param(0.0, 20.0, "CAD", lo_open=True)
    woschni_c1: float = param(0.0, 20.0, lo_open=True)  #: Woschni gas-velocity coefficient (gas exchange)
    #: exhaust manifold branch (1, 2) of cylinder 1..n (twin-entry turbine)
    exhaust_branch: tuple[int, ...] = param(1, 2)
    branch_volume_m3: float = param(0.0, 0.1, "m3", lo_open=True)  #: volume of one exhaust branch, m^3
    #: width of the blowdown mass-flow pulse entering the branch, CAD
    blowdown_width_cad: float = param(0.0, 360.0, "CAD", lo_open=True)
    #: a cylinder's last EVO state older than this (cycles) is re-made by a warm-up cycle
    stale_cycles: float = param(0.0, 100.0, "cycles", lo_open=True)

    def validate(self) -> None:
        """The fine steps are no coarser than the coarse one."""
        _order("overlap_cad", self.overlap_cad, "<=", "coarse_cad", self.coarse_cad, "CAD")
        _order("event_cad", self.event_cad, "<=", "coarse_cad", self.coarse_cad, "CAD")


@dataclass(frozen=True)
class Walls:
    """Lumped wall temperature per cylinder: C dT_w/dt = Q_wall - (T_w - T_coolant) / R."""

    coolant_K: float = param(230.0, 420.0, "K")
    resistance_K_per_W: float = param(0.0, 1.0, "K/W", lo_open=True)
    capacity_J_per_K: float = param(0.0, 1e6, "J/K", lo_open=True)
    initial_K: float = param(230.0, 800.0, "K")


@dataclass(frozen=True)
class Injection:
    """Common-rail injector: nozzle flow gives the (top-hat) injection rate, duration from the fuel mass."""

    #: rail pressure at the reference fuel mass, bar
    rail_pressure_bar: float = param(300.0, 4000.0, "bar", lo_open=True)
    #: reference fuel mass of the rail-pressure map, mg/cycle
    rail_ref_fuel_mg: float = param(0.0, 1000.0, "mg", lo_open=True)
    #: rail pressure x (m_f / m_ref)^k (rail-pressure map rising with load), -
    rail_fuel_exp: float = param(0.0, 3.0)
    rail_min_bar: float = param(300.0, 4000.0, "bar", lo_open=True)  #: <= rail_pressure_bar
    rail_max_bar: float = param(300.0, 4000.0, "bar", lo_open=True)  #: >= rail_pressure_bar
    n_holes: int = param(1, 20)
    hole_diameter_m: float = param(0.0, 0.001, "m", lo_open=True)
    nozzle_cd: float = param(0.0, 1.0, lo_open=True)
    fuel_density_kg_m3: float = param(600.0, 1000.0, "kg/m3")

    def validate(self) -> None:
        """The reference rail pressure lies inside the rail limits."""
        _order("rail_pressure_bar", self.rail_pressure_bar, "<=", "rail_max_bar", self.rail_max_bar, "bar")
        _order("rail_min_bar", self.rail_min_bar, "<=", "rail_pressure_bar", self.rail_pressure_bar, "bar")


@dataclass(frozen=True)
class Combustion:
    """Crank-angle model constants: grid, Woschni, ignition delay, mixing-controlled (Chmela-Orthaber)."""

    grid_cad: float = param(0.0, 5.0, "CAD", lo_open=True)
    gamma_motored: float = param(1.0, 1.67, lo_open=True, hi_open=True)
    gamma_burned: float = param(1.0, 1.67, lo_open=True, hi_open=True)
    gamma_switch_cad: float = param(-90.0, 90.0, "CAD")
    woschni_c1: float = param(0.0, 20.0, lo_open=True)
    woschni_c2: float = param(0.0, 0.1, "m/(s K)")
    woschni_z_max: float = param(1.0, 100.0)  #: limit of (w + w_combustion)/w in the fired Woschni pass, -
    tau_A_ms: float = param(0.0, 100.0, "ms", lo_open=True)
    tau_Ea_K: float = param(0.0, 10000.0, "K")
    tau_p_exp: float = param(0.0, 3.0)
    tau_phi_exp: float = param(0.0, 3.0)
    tau_o2_exp: float = param(0.0, 3.0)
    burn_grid_cad: float = param(0.0, 5.0, "CAD", lo_open=True)  #: step of the burn grid that starts at SOI
    c_mod_per_ms: float = param(0.0, 10.0, "1/ms", lo_open=True)  #: Chmela-Orthaber mixing-rate constant
    c_rate_s: float = param(0.0, 0.1, "s")  #: Chmela-Orthaber C_rate (multiplies sqrt(k) / V^(1/3)), s
    c_turb: float = param(0.0, 1.0)  #: fraction of the injection kinetic energy that feeds turbulence, -
    c_diss_per_ms: float = param(0.0, 10.0, "1/ms", lo_open=True)  #: dissipation rate of the turbulence
    mix_air_ratio: float = param(0.0, 100.0)  #: lambda_diff L_st: air mass entrained per fuel mass, -
    #: L_st of the diluted charge ~ (x_O2,ref / x_O2)^k (1: stoichiometric gas need), -
    lst_o2_exp: float = param(0.0, 2.0)
    #: reference (fresh-air) O2 mass fraction of the ignition delay (x_O2 / o2_ref)^-tau_o2_exp, the mixing
    #: rate (x_O2 / o2_ref)^o2_rate_exp and L_st (o2_ref / x_O2)^lst_o2_exp, -
    o2_ref: float = param(0.0, 0.3, lo_open=True)
    o2_rate_exp: float = param(0.0, 3.0)
    #: reference IVC pressure of the charge-density factor (p_IVC/p_ref)^p_exp
    p_ref_pa: float = param(0.0, 1e7, "Pa", lo_open=True)
    p_exp: float = param(0.0, 3.0)  #: boost (charge density) effect on the spray mixing rate, -
    #: b: the premixed pool is prepared at b x the mixing rate (0 < b <= 1: CA50 monotonic in SOC), -
    premix_prep_frac: float = param(0.0, 1.0, lo_open=True)
    premix_dur_cad: float = param(0.0, 60.0, "CAD", lo_open=True)  #: premixed burn duration (Wiebe 99.9 %)
    premix_wiebe_m: float = param(0.0, 10.0)  #: premixed Wiebe shape m, -
    comb_eff: float = param(0.0, 1.0, lo_open=True)
    lhv_J_per_kg: float = param(0.0, 1e8, "J/kg", lo_open=True)


@dataclass(frozen=True)
class Cylinders:
    """Per-cylinder spread, n_cyl values each (index 0 = cylinder 1); the reference notes give the sizing."""

    fuel_rel_offset: Floats = param(-0.2, 0.2)  #: injector fuel delivery drift, -
    #: injector hydraulic timing offset (actual - commanded SOI), CAD
    soi_offset_cad: Floats = param(-5.0, 5.0, "CAD")
    intake_cd_rel_offset: Floats = param(-0.3, 0.3)  #: intake port/runner flow-coefficient difference, -
    #: exhaust-branch pulse seen at the valve (runner length/junction), relative, -
    pulse_rel_gain: Floats = param(0.0, 3.0)
    #: coolant temperature at the cylinder's jacket minus walls.coolant_K, K
    coolant_offset_K: Floats = param(-30.0, 30.0, "K")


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
    envelope: Envelope

    def validate(self) -> None:
        """The rules that need the number of cylinders: orders are permutations, one value per cylinder."""
        check_text("name", self.name, "an engine name")
        n = self.geometry.n_cyl
        for key, order in (("geometry.firing_order", self.geometry.firing_order),
                           ("intake_mixing.runner_position", self.intake_mixing.runner_position)):
            if sorted(order) != list(range(1, n + 1)):
                problem = f"expected a permutation of 1..{n} (each cylinder once), got {excerpt(list(order))}"
                raise Invalid(key, problem)
        per_cylinder = [("intake_mixing.jet_pattern", self.intake_mixing.jet_pattern),
                        ("gas_exchange.exhaust_branch", self.gas_exchange.exhaust_branch)]
        per_cylinder += [(f"cylinders.{f.name}", getattr(self.cylinders, f.name))
                         for f in dataclasses.fields(Cylinders)]
        for key, values in per_cylinder:
            if len(values) != n:
                raise Invalid(key, f"expected {n} values (one per cylinder), got {len(values)}")
        g = self.geometry  # the air path's displacement is the geometry's, not a second fact
        v_d = n * math.pi / 4.0 * g.bore_m**2 * g.stroke_m
        if abs(self.airpath.V_d - v_d) > 0.005 * v_d:
            problem = f"expected the geometry's displacement n_cyl pi/4 bore^2 stroke = {v_d:.6f} m3"
            raise Invalid("airpath.V_d", f"{problem} (within 0.5 %), got {self.airpath.V_d:g}")


def parse_engine_config(data: Any, source: str | None = None) -> EngineConfig:
    """Build an :class:`EngineConfig` from a parsed YAML mapping.

    Raises
    ------
    PlantConfigError
        On unknown, missing or ill-typed keys or a value outside its range: one line
        ``"[<source>: ]<section>.<key>: <problem>"``.
    """
    return load(EngineConfig, data, source=source, error=PlantConfigError)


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
        On a missing file, bad YAML, unknown, missing or ill-typed keys or a value outside its
        range (the message names the file and the key).
    """
    try:
        source, data = read_engine_data(engine)
    except EngineFileError as exc:
        raise PlantConfigError(str(exc)) from None
    data.pop("ecu", None)
    return parse_engine_config(data, source)
