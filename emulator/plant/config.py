"""Engine configuration: frozen, typed dataclasses parsed once from YAML (unknown keys rejected).

The shipped file is ``maxxforce13.yaml`` next to this module; every value is documented there.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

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
    egr_area_scale: float
    vgt_area_scale: float
    compressor_flow_scale: float
    u_vgt_min_pct: float
    psi_c_nominal: float
    w_t_init_rad_s: float
    substep_s: float


@dataclass(frozen=True)
class ChargeTemp:
    """Charge-air / EGR cooler model driving the intake manifold temperature toward the target."""

    tau_s: float
    intercooler_eff: float
    egr_cooler_eff: float
    coolant_K: float
    trim_gain_per_s: float
    trim_limit_K: float


@dataclass(frozen=True)
class AirPathControl:
    """Closed-loop air-path response (boost and EGR loops) and the exhaust back-pressure map."""

    boost_wn_rad_s: float
    boost_zeta: float
    boost_rate_max_bar_s: float
    egr_wn_rad_s: float
    egr_zeta: float
    pem_ratio_base: float
    pem_ratio_per_egr: float
    pem_ratio_per_bar: float


@dataclass(frozen=True)
class GasExchange:
    """Cylinder-filling corrections from manifold states to IVC states."""

    p_loss_at_1500rpm: float
    ram_gain_at_1500rpm: float
    wall_heating_K: float
    xr_scale: float
    xr_egr_exp: float
    xr_speed_exp: float
    residual_cool_frac: float


@dataclass(frozen=True)
class Combustion:
    """Crank-angle model constants: grid, Woschni, ignition-delay Arrhenius law, double Wiebe."""

    grid_cad: float
    T_wall_K: float
    gamma_motored: float
    gamma_burned: float
    gamma_switch_cad: float
    woschni_c1: float
    woschni_c2: float
    tau_A_ms: float
    tau_Ea_K: float
    tau_p_exp: float
    tau_phi_exp: float
    tau_o2_exp: float
    premix_frac_max: float
    premix_frac_delay_gain: float
    premix_dur_cad: float
    premix_m: float
    diff_dur_cad: float
    diff_m: float
    dur_dilution_exp: float
    dur_phi_exp: float
    dur_speed_exp: float
    dur_boost_exp: float
    wiebe_a: float
    comb_eff: float
    lhv_J_per_kg: float


@dataclass(frozen=True)
class Cylinders:
    """Per-cylinder spread (index 0 = cylinder 1), see the reference notes for the sizing."""

    egr_rel_offset: Floats
    t_ivc_offset_K: Floats
    fuel_rel_offset: Floats
    p_ivc_rel_offset: Floats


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
    airpath_control: AirPathControl
    gas_exchange: GasExchange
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
    if not 0.0 < cfg.airpath.substep_s <= 0.005:
        raise PlantConfigError("airpath.substep_s: expected 0..0.005 s")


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


def load_engine_config(path: str | Path | None = None) -> EngineConfig:
    """Load the engine configuration from YAML.

    Parameters
    ----------
    path : str or Path or None
        YAML file; ``None`` loads the shipped ``emulator/plant/maxxforce13.yaml``.

    Returns
    -------
    EngineConfig

    Raises
    ------
    PlantConfigError
        On unknown, missing or ill-typed keys.
    """
    if path is None:
        text = resources.files(__package__).joinpath("maxxforce13.yaml").read_text(encoding="utf-8")
    else:
        text = Path(path).read_text(encoding="utf-8")
    return parse_engine_config(yaml.safe_load(text))
