"""Control-oriented combustion-phasing model (Sui, Hall & Kapadia), as pure functions.

Equations implemented (numbers refer to the paper):

- Eq. (1)  EGR fraction from O2 mole fractions.
- Eq. (3)  per-cylinder temperature at IVC, ``t_ivc_K``.
- Eq. (4)  per-cylinder pressure at IVC, ``p_ivc_bar``.
- Polytropic compression IVC -> SOI with exponent ``kc`` (the terms inside Eq. (35)).
- Eqs. (13)-(18) CA50 prediction in state-space form ``y = u + alpha x1 + beta x2``.
- Eq. (35)  feedforward SOI.

Units at the public interface are fixed: pressure in bar absolute, speed in rpm, temperature in K,
crank angle in CAD aTDC (firing TDC = 0), EGR and residual fractions as fractions 0..1.
The coefficient file declares the units its coefficients assume (``units:`` section); the
functions convert the interface quantities into those units before applying the correlations,
and convert pressures back to bar. The dilution fraction ``X_d = EGR + X_r`` of Eqs. (16), (35)
is a mass fraction by definition (Eq. (8), nomenclature) and is always formed from fractions,
whatever unit the file declares for EGR (the EGR unit applies to Eqs. (3) and (15)).

This module imports neither ``emulator`` nor any CAN library.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from common.yamlfile import read_yaml

__all__ = [
    "CYLINDERS",
    "MODELS_DIR",
    "PAPER_GEOMETRY",
    "X_R_MEAN",
    "CombustionCoefficients",
    "ControlModel",
    "CylinderCoefficients",
    "EngineGeometry",
    "ModelFileError",
    "ModelStates",
    "ModelUnits",
    "alpha",
    "beta",
    "ca50_predict",
    "cylinder_volume_m3",
    "egr_from_o2",
    "load_model",
    "model_states",
    "p_ivc_bar",
    "p_soi_bar",
    "soi_feedforward",
    "t_ivc_K",
    "t_soi_K",
    "x1",
    "x2",
]

#: Cylinder numbers (1-based, as in the paper's Tables 3-4).
CYLINDERS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
#: Mean residual gas fraction used by the paper's feedforward law (text after Eq. (35)).
X_R_MEAN: float = 0.0642
#: Directory holding the shipped model files.
MODELS_DIR: Path = Path(__file__).resolve().parent / "models"


class ModelFileError(ValueError):
    """A model coefficient file is missing, malformed, or has an unknown/invalid key."""


# --------------------------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class EngineGeometry:
    """Slider-crank geometry of one cylinder (paper Table 1, valve timing Table 2).

    Parameters
    ----------
    bore_m, stroke_m, conrod_m : float
        Bore, stroke and connecting-rod length in m.
    compression_ratio : float
        Geometric compression ratio r_c (-).
    ivc_cad : float
        Intake valve closing in CAD aTDC (firing).
    """

    bore_m: float = 0.126
    stroke_m: float = 0.166
    conrod_m: float = 0.251
    compression_ratio: float = 17.0
    ivc_cad: float = -148.5

    @property
    def displaced_volume_m3(self) -> float:
        """Displaced volume V_d = pi B^2 S / 4 in m^3 (2.0699 L for the Maxxforce 13)."""
        return math.pi * self.bore_m**2 / 4.0 * self.stroke_m

    @property
    def clearance_volume_m3(self) -> float:
        """Clearance volume V_c = V_d / (r_c - 1) in m^3 (0.1294 L)."""
        return self.displaced_volume_m3 / (self.compression_ratio - 1.0)


#: Navistar Maxxforce 13 geometry used by the paper.
PAPER_GEOMETRY = EngineGeometry()


def cylinder_volume_m3(theta_cad: float, geometry: EngineGeometry = PAPER_GEOMETRY) -> float:
    """Cylinder volume from the slider-crank relation.

    ``V = V_c + (pi B^2/4) (l + a - a cos(theta) - sqrt(l^2 - a^2 sin^2(theta)))``, ``a = S/2``.

    Parameters
    ----------
    theta_cad : float
        Crank angle in CAD aTDC (0 = TDC, V = V_c; +-180 = BDC).
    geometry : EngineGeometry
        Cylinder geometry.

    Returns
    -------
    float
        Volume in m^3 (V_IVC at -148.5 CAD = 2.094e-3 m^3).
    """
    a = geometry.stroke_m / 2.0
    lrod = geometry.conrod_m
    th = math.radians(theta_cad)
    s = lrod + a - a * math.cos(th) - math.sqrt(lrod * lrod - (a * math.sin(th)) ** 2)
    return geometry.clearance_volume_m3 + math.pi * geometry.bore_m**2 / 4.0 * s


# --------------------------------------------------------------------------------------------- coefficients

_PRESSURE_PER_BAR = {"bar": 1.0, "kPa": 100.0, "Pa": 1.0e5}
_SPEED_PER_RPM = {"rpm": 1.0}
_TEMPERATURE_UNITS = ("K",)
_EGR_PER_FRACTION = {"fraction": 1.0, "percent": 100.0}


@dataclass(frozen=True)
class ModelUnits:
    """Units the coefficients of a model file assume.

    Parameters
    ----------
    pressure : {"bar", "kPa", "Pa"}
        Unit of P_im, P_IVC and P_SOI inside Eqs. (3), (4), (15).
    speed : {"rpm"}
        Unit of N inside Eqs. (3), (4), (17).
    temperature : {"K"}
        Unit of T_im, T_IVC, T_SOI (absolute temperature only).
    egr : {"percent", "fraction"}
        Unit of EGR inside Eqs. (3) and (15).
    """

    pressure: str = "bar"
    speed: str = "rpm"
    temperature: str = "K"
    egr: str = "percent"

    def __post_init__(self) -> None:
        checks = (
            ("pressure", self.pressure, tuple(_PRESSURE_PER_BAR)),
            ("speed", self.speed, tuple(_SPEED_PER_RPM)),
            ("temperature", self.temperature, _TEMPERATURE_UNITS),
            ("egr", self.egr, tuple(_EGR_PER_FRACTION)),
        )
        for name, value, allowed in checks:
            if value not in allowed:
                raise ValueError(f"Expected units.{name} in {list(allowed)}, but got {value!r}")

    def pressure_from_bar(self, p_bar: float) -> float:
        """Convert a pressure in bar to the file's pressure unit."""
        return p_bar * _PRESSURE_PER_BAR[self.pressure]

    def pressure_to_bar(self, p: float) -> float:
        """Convert a pressure in the file's unit to bar."""
        return p / _PRESSURE_PER_BAR[self.pressure]

    def speed_from_rpm(self, n_rpm: float) -> float:
        """Convert a speed in rpm to the file's speed unit."""
        return n_rpm * _SPEED_PER_RPM[self.speed]

    def egr_from_fraction(self, egr: float) -> float:
        """Convert an EGR fraction (0..1) to the file's EGR unit."""
        return egr * _EGR_PER_FRACTION[self.egr]


@dataclass(frozen=True)
class CylinderCoefficients:
    """Per-cylinder intake-gas coefficients: c1..c7 of Eq. (3) (Table 3), c8, c9 of Eq. (4) (Table 4)."""

    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    c7: float
    c8: float
    c9: float


@dataclass(frozen=True)
class CombustionCoefficients:
    """Shared CA50 coefficients of Eqs. (13)-(18), (35) (Table 5) and the polytropic exponent ``kc``."""

    c10: float
    c11: float
    c12: float
    c13: float
    c14: float
    c16: float
    c17: float
    c18: float
    kc: float


@dataclass(frozen=True)
class ControlModel:
    """Complete control-oriented model: units, six cylinders' coefficients, shared coefficients.

    Parameters
    ----------
    units : ModelUnits
        Units the coefficients assume.
    cylinders : tuple of CylinderCoefficients, length 6
        Index 0 is cylinder 1.
    combustion : CombustionCoefficients
        Shared coefficients.
    source : str
        Where the coefficients came from (file path or ``"<code>"``).
    description : str
        Free text from the file (provenance).
    """

    units: ModelUnits
    cylinders: tuple[CylinderCoefficients, ...]
    combustion: CombustionCoefficients
    source: str = "<code>"
    description: str = ""

    def __post_init__(self) -> None:
        if len(self.cylinders) != len(CYLINDERS):
            raise ValueError(f"Expected {len(CYLINDERS)} cylinders, but got {len(self.cylinders)}")

    def cylinder(self, cylinder: int) -> CylinderCoefficients:
        """Coefficients of ``cylinder`` (1..6)."""
        if cylinder not in CYLINDERS:
            raise ValueError(f"Expected cylinder in 1..6, but got {cylinder!r}")
        return self.cylinders[cylinder - 1]


# --------------------------------------------------------------------------------------------- loading

_TOP_KEYS = ("units", "cylinders", "combustion", "description")
_UNIT_KEYS = tuple(f.name for f in fields(ModelUnits))
_CYL_KEYS = tuple(f.name for f in fields(CylinderCoefficients))
_COMB_KEYS = tuple(f.name for f in fields(CombustionCoefficients))


def _err(path: Path | str, key: str, msg: str) -> ModelFileError:
    return ModelFileError(f"{path}: {key}: {msg}")


def _check_keys(path: Path | str, where: str, data: Any, allowed: tuple[str, ...], required: bool) -> None:
    if not isinstance(data, Mapping):
        raise _err(path, where, f"Expected a mapping, but got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            prefix = f"{where}." if where else ""
            raise _err(path, f"{prefix}{key}", f"Unknown key; expected one of {list(allowed)}")
    if required:
        for key in allowed:
            if key not in data:
                prefix = f"{where}." if where else ""
                raise _err(path, f"{prefix}{key}", "Missing key")


def _number(path: Path | str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        hint = " (YAML 1.1 floats need a dot, e.g. 1.0e-5)" if isinstance(value, str) else ""
        raise _err(path, key, f"Expected a number, but got {value!r}{hint}")
    x = float(value)
    if not math.isfinite(x):
        raise _err(path, key, f"Expected a finite number, but got {value!r}")
    return x


def _parse_model(path: Path | str, data: Any) -> ControlModel:
    _check_keys(path, "", data, _TOP_KEYS, required=False)
    for key in ("units", "cylinders", "combustion"):
        if key not in data:
            raise _err(path, key, "Missing key")
    units_raw = data["units"]
    _check_keys(path, "units", units_raw, _UNIT_KEYS, required=True)
    try:
        units = ModelUnits(**{k: str(units_raw[k]) for k in _UNIT_KEYS})
    except ValueError as exc:
        raise _err(path, "units", str(exc)) from exc

    cyl_raw = data["cylinders"]
    if not isinstance(cyl_raw, Mapping):
        raise _err(path, "cylinders", f"Expected a mapping 1..6, but got {type(cyl_raw).__name__}")
    for key in cyl_raw:
        if isinstance(key, bool) or key not in CYLINDERS:
            raise _err(path, f"cylinders.{key}", "Unknown cylinder; expected integer keys 1..6")
    cylinders = []
    for n in CYLINDERS:
        if n not in cyl_raw:
            raise _err(path, f"cylinders.{n}", "Missing cylinder")
        where = f"cylinders.{n}"
        _check_keys(path, where, cyl_raw[n], _CYL_KEYS, required=True)
        cylinders.append(
            CylinderCoefficients(**{k: _number(path, f"{where}.{k}", cyl_raw[n][k]) for k in _CYL_KEYS})
        )

    comb_raw = data["combustion"]
    _check_keys(path, "combustion", comb_raw, _COMB_KEYS, required=True)
    combustion = CombustionCoefficients(
        **{k: _number(path, f"combustion.{k}", comb_raw[k]) for k in _COMB_KEYS}
    )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _err(path, "description", f"Expected a string, but got {description!r}")
    return ControlModel(
        units=units,
        cylinders=tuple(cylinders),
        combustion=combustion,
        source=str(path),
        description=description,
    )


def load_model(path: str | Path | None = None) -> ControlModel:
    """Load model coefficients from a YAML file (schema documented in ``models/paper.yaml``).

    Parameters
    ----------
    path : str or Path, optional
        Model file. ``None`` loads ``controller/models/default.yaml`` if it exists (written by the
        calibration step), else ``controller/models/paper.yaml`` (the paper's Tables 3-5).

    Returns
    -------
    ControlModel

    Raises
    ------
    ModelFileError
        File missing or not YAML, unknown keys, missing cylinders/keys, non-numeric or non-finite
        coefficients, unsupported units. The message names the file and the key.
    """
    if path is None:
        default = MODELS_DIR / "default.yaml"
        path = default if default.exists() else MODELS_DIR / "paper.yaml"
    path = Path(path)
    return _parse_model(path, read_yaml(path, "model file", ModelFileError))


# --------------------------------------------------------------------------------------------- equations


def _check_fraction(name: str, value: float) -> None:
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise ValueError(f"Expected {name} to be a fraction in [0, 1], but got {value!r}")


def egr_from_o2(x_o2_amb: float, x_o2_int: float, x_o2_exh: float) -> float:
    """EGR fraction from oxygen fractions, Eq. (1).

    ``EGR = (x_O2,amb - x_O2,int) / (x_O2,amb - x_O2,exh)``.

    Parameters
    ----------
    x_o2_amb, x_o2_int, x_o2_exh : float
        O2 fractions (0..1) of ambient air, intake manifold and exhaust manifold.

    Returns
    -------
    float
        EGR fraction (0..1, not percent). Sensor noise can make the ratio slightly negative or
        above one; the result is returned as computed (not clipped) so callers can detect it.

    Raises
    ------
    ValueError
        An input is not a fraction in [0, 1], or ``x_O2,amb - x_O2,exh`` is (numerically) zero.
    """
    for name, v in (("x_o2_amb", x_o2_amb), ("x_o2_int", x_o2_int), ("x_o2_exh", x_o2_exh)):
        _check_fraction(name, v)
    den = x_o2_amb - x_o2_exh
    if abs(den) < 1e-9:
        raise ValueError(
            f"Expected x_o2_amb != x_o2_exh (Eq. (1) denominator), but got {x_o2_amb!r} and {x_o2_exh!r}"
        )
    return (x_o2_amb - x_o2_int) / den


def t_ivc_K(
    model: ControlModel,
    cylinder: int,
    *,
    t_im_K: float,
    p_im_bar: float,
    speed_rpm: float,
    phi: float,
    egr: float,
) -> float:
    """Temperature at IVC of one cylinder, Eq. (3).

    ``T_IVC = (c1 T_im^2 + c2 T_im + c3) phi^c4 N^c5 P_im^c7 / (1 + EGR)^c6``.

    Parameters
    ----------
    model : ControlModel
        Coefficients; P_im, N and EGR are converted into ``model.units``.
    cylinder : int
        1..6.
    t_im_K : float
        Intake manifold temperature in K.
    p_im_bar : float
        Intake manifold pressure in bar absolute.
    speed_rpm : float
        Engine speed in rpm.
    phi : float
        Fuel equivalence ratio (-).
    egr : float
        EGR fraction (0..1).

    Returns
    -------
    float
        T_IVC in K.
    """
    c = model.cylinder(cylinder)
    u = model.units
    p = u.pressure_from_bar(p_im_bar)
    n = u.speed_from_rpm(speed_rpm)
    e = u.egr_from_fraction(egr)
    poly = c.c1 * t_im_K**2 + c.c2 * t_im_K + c.c3
    return poly * phi**c.c4 * n**c.c5 * p**c.c7 / (1.0 + e) ** c.c6


def p_ivc_bar(
    model: ControlModel, cylinder: int, *, t_im_K: float, p_im_bar: float, speed_rpm: float
) -> float:
    """Pressure at IVC of one cylinder, Eq. (4): ``P_IVC = T_im^c8 N^c9 P_im``.

    Parameters
    ----------
    model : ControlModel
        Coefficients; P_im and N are converted into ``model.units``.
    cylinder : int
        1..6.
    t_im_K : float
        Intake manifold temperature in K.
    p_im_bar : float
        Intake manifold pressure in bar absolute.
    speed_rpm : float
        Engine speed in rpm.

    Returns
    -------
    float
        P_IVC in bar absolute.
    """
    c = model.cylinder(cylinder)
    u = model.units
    p = u.pressure_from_bar(p_im_bar)
    n = u.speed_from_rpm(speed_rpm)
    return u.pressure_to_bar(t_im_K**c.c8 * n**c.c9 * p)


def _volume_ratio(soi_cad: float, geometry: EngineGeometry) -> float:
    return cylinder_volume_m3(geometry.ivc_cad, geometry) / cylinder_volume_m3(soi_cad, geometry)


def p_soi_bar(p_ivc: float, soi_cad: float, kc: float, geometry: EngineGeometry = PAPER_GEOMETRY) -> float:
    """Pressure at SOI by polytropic compression from IVC (inside Eq. (35)).

    ``P_SOI = P_IVC (V_IVC / V_SOI)^kc``.

    Parameters
    ----------
    p_ivc : float
        Pressure at IVC in bar absolute (any unit; the result has the same unit).
    soi_cad : float
        Crank angle of SOI in CAD aTDC.
    kc : float
        Polytropic exponent (-), Table 5.
    geometry : EngineGeometry
        Gives V_IVC (at ``geometry.ivc_cad``) and V_SOI.

    Returns
    -------
    float
        P_SOI in the unit of ``p_ivc`` (bar).
    """
    return p_ivc * _volume_ratio(soi_cad, geometry) ** kc


def t_soi_K(t_ivc: float, soi_cad: float, kc: float, geometry: EngineGeometry = PAPER_GEOMETRY) -> float:
    """Temperature at SOI by polytropic compression from IVC (inside Eq. (35)).

    ``T_SOI = T_IVC (V_IVC / V_SOI)^(kc - 1)``.

    Parameters
    ----------
    t_ivc : float
        Temperature at IVC in K.
    soi_cad : float
        Crank angle of SOI in CAD aTDC.
    kc : float
        Polytropic exponent (-).
    geometry : EngineGeometry
        Gives V_IVC and V_SOI.

    Returns
    -------
    float
        T_SOI in K.
    """
    return t_ivc * _volume_ratio(soi_cad, geometry) ** (kc - 1.0)


def alpha(n_rpm: float, phi: float, model: ControlModel) -> float:
    """State coefficient alpha, Eq. (17): ``alpha = N phi^-c12`` (CAD per unit x1).

    Parameters
    ----------
    n_rpm : float
        Engine speed in rpm (converted into ``model.units.speed``).
    phi : float
        Fuel equivalence ratio (-).
    model : ControlModel
        Supplies c12.
    """
    return model.units.speed_from_rpm(n_rpm) * phi ** (-model.combustion.c12)


def beta(phi: float, model: ControlModel) -> float:
    """State coefficient beta, Eq. (18): ``beta = phi^c17`` (-).

    Parameters
    ----------
    phi : float
        Fuel equivalence ratio (-).
    model : ControlModel
        Supplies c17.
    """
    return phi**model.combustion.c17


def x1(model: ControlModel, *, egr: float, p_soi: float, t_soi: float) -> float:
    """Ignition-delay state x1, Eq. (15): ``x1 = (c10 EGR + c11) exp(c13 P_SOI^c14 / T_SOI)``.

    Parameters
    ----------
    model : ControlModel
        Coefficients; EGR and P_SOI are converted into ``model.units``.
    egr : float
        EGR fraction (0..1).
    p_soi : float
        Pressure at SOI in bar absolute.
    t_soi : float
        Temperature at SOI in K.

    Returns
    -------
    float
        x1 (CAD per unit alpha).
    """
    c = model.combustion
    u = model.units
    e = u.egr_from_fraction(egr)
    p = u.pressure_from_bar(p_soi)
    return (c.c10 * e + c.c11) * math.exp(c.c13 * p**c.c14 / t_soi)


def x2(model: ControlModel, *, egr: float, x_r: float = X_R_MEAN) -> float:
    """Burn-duration state x2, Eq. (16): ``x2 = c18 (1 + X_d)^c16`` with ``X_d = EGR + X_r`` (Eq. (35)).

    Parameters
    ----------
    model : ControlModel
        Supplies c16, c18.
    egr : float
        EGR fraction (0..1). X_d is always a mass fraction, independent of ``model.units.egr``.
    x_r : float
        Residual gas fraction (0..1), default the paper's mean 0.0642.

    Returns
    -------
    float
        x2 (CAD per unit beta).
    """
    c = model.combustion
    return c.c18 * (1.0 + egr + x_r) ** c.c16


@dataclass(frozen=True)
class ModelStates:
    """Intermediate and state values of the model at one operating point and SOI.

    Attributes
    ----------
    t_ivc_K, p_ivc_bar, t_soi_K, p_soi_bar : float
        Eqs. (3), (4) and the polytropic SOI values (K, bar absolute).
    x1, x2 : float
        States, Eqs. (15), (16).
    alpha, beta : float
        Coefficients, Eqs. (17), (18).
    """

    t_ivc_K: float
    p_ivc_bar: float
    t_soi_K: float
    p_soi_bar: float
    x1: float
    x2: float
    alpha: float
    beta: float


def model_states(
    model: ControlModel,
    cylinder: int,
    soi_cad: float,
    *,
    speed_rpm: float,
    p_im_bar: float,
    t_im_K: float,
    egr: float,
    phi: float,
    x_r: float = X_R_MEAN,
    geometry: EngineGeometry = PAPER_GEOMETRY,
) -> ModelStates:
    """Evaluate Eqs. (3), (4), polytropic SOI state and Eqs. (15)-(18) at one operating point.

    Parameters
    ----------
    model : ControlModel
        Coefficients.
    cylinder : int
        1..6.
    soi_cad : float
        SOI that sets V_SOI, in CAD aTDC.
    speed_rpm, p_im_bar, t_im_K : float
        Engine speed (rpm), intake manifold pressure (bar absolute) and temperature (K).
    egr : float
        EGR fraction (0..1), e.g. from :func:`egr_from_o2`.
    phi : float
        Fuel equivalence ratio (-).
    x_r : float
        Residual gas fraction (0..1).
    geometry : EngineGeometry
        Cylinder geometry.

    Returns
    -------
    ModelStates
    """
    kc = model.combustion.kc
    tivc = t_ivc_K(model, cylinder, t_im_K=t_im_K, p_im_bar=p_im_bar, speed_rpm=speed_rpm, phi=phi, egr=egr)
    pivc = p_ivc_bar(model, cylinder, t_im_K=t_im_K, p_im_bar=p_im_bar, speed_rpm=speed_rpm)
    tsoi = t_soi_K(tivc, soi_cad, kc, geometry)
    psoi = p_soi_bar(pivc, soi_cad, kc, geometry)
    return ModelStates(
        t_ivc_K=tivc,
        p_ivc_bar=pivc,
        t_soi_K=tsoi,
        p_soi_bar=psoi,
        x1=x1(model, egr=egr, p_soi=psoi, t_soi=tsoi),
        x2=x2(model, egr=egr, x_r=x_r),
        alpha=alpha(speed_rpm, phi, model),
        beta=beta(phi, model),
    )


def ca50_predict(
    model: ControlModel,
    cylinder: int,
    soi_cad: float,
    *,
    speed_rpm: float,
    p_im_bar: float,
    t_im_K: float,
    egr: float,
    phi: float,
    x_r: float = X_R_MEAN,
    geometry: EngineGeometry = PAPER_GEOMETRY,
) -> float:
    """Predicted CA50, Eq. (13) in the state-space form of Eq. (14): ``y = u + alpha x1 + beta x2``.

    P_SOI and T_SOI are evaluated at ``soi_cad`` itself (the prediction, not the one-cycle-late
    feedforward approximation of Eq. (35)).

    Parameters
    ----------
    model, cylinder, soi_cad, speed_rpm, p_im_bar, t_im_K, egr, phi, x_r, geometry
        As in :func:`model_states`.

    Returns
    -------
    float
        CA50 in CAD aTDC.
    """
    s = model_states(
        model, cylinder, soi_cad, speed_rpm=speed_rpm, p_im_bar=p_im_bar, t_im_K=t_im_K,
        egr=egr, phi=phi, x_r=x_r, geometry=geometry,
    )  # fmt: skip
    return soi_cad + s.alpha * s.x1 + s.beta * s.x2


def soi_feedforward(
    model: ControlModel,
    cylinder: int,
    ca50_ref_cad: float,
    soi_prev_cad: float,
    *,
    speed_rpm: float,
    p_im_bar: float,
    t_im_K: float,
    egr: float,
    phi: float,
    x_r: float = X_R_MEAN,
    geometry: EngineGeometry = PAPER_GEOMETRY,
) -> float:
    """Feedforward SOI, Eq. (35).

    ``SOI = CA50_ref - (c10 EGR + c11) N phi^-c12 exp(c13 P_SOI^c14 / T_SOI)``
    ``      - c18 (1 + EGR + X_r)^c16 phi^c17``
    with ``P_SOI = P_IVC (V_IVC/V_SOI)^kc``, ``T_SOI = T_IVC (V_IVC/V_SOI)^(kc-1)`` and V_SOI taken at the
    previous cycle's SOI (the paper's one-step approximation instead of iterating Eq. (35)).

    Parameters
    ----------
    model : ControlModel
        Coefficients.
    cylinder : int
        1..6.
    ca50_ref_cad : float
        CA50 reference in CAD aTDC.
    soi_prev_cad : float
        SOI applied in the previous cycle of this cylinder, CAD aTDC (sets V_SOI).
    speed_rpm, p_im_bar, t_im_K, egr, phi, x_r, geometry
        As in :func:`model_states`; ``x_r`` defaults to the paper's mean 0.0642.

    Returns
    -------
    float
        Unlimited SOI command in CAD aTDC.
    """
    s = model_states(
        model, cylinder, soi_prev_cad, speed_rpm=speed_rpm, p_im_bar=p_im_bar, t_im_K=t_im_K,
        egr=egr, phi=phi, x_r=x_r, geometry=geometry,
    )  # fmt: skip
    return ca50_ref_cad - s.alpha * s.x1 - s.beta * s.x2
