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

The coefficients' data classes live in :mod:`controller.coefficients`, the coefficient file's reader
and writer in :mod:`controller.model_file`, the slider-crank geometry in :mod:`controller.geometry`;
their public names are re-exported here. This module imports neither ``emulator`` nor any CAN library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .coefficients import CYLINDERS, CombustionCoefficients, ControlModel, CylinderCoefficients, ModelUnits
from .geometry import PAPER_GEOMETRY, EngineGeometry, cylinder_volume_m3, volume_ratio
from .model_file import MODELS_DIR, ModelFileError, format_model, load_model, write_model

__all__ = [
    "CYLINDERS",
    "MODELS_DIR",
    "PAPER_GEOMETRY",
    "X_O2_AMB",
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
    "format_model",
    "load_model",
    "model_states",
    "p_ivc_bar",
    "p_soi_bar",
    "soi_feedforward",
    "t_ivc_K",
    "t_soi_K",
    "volume_ratio",
    "write_model",
    "x1",
    "x2",
]

#: Mean residual gas fraction used by the paper's feedforward law (text after Eq. (35)).
X_R_MEAN: float = 0.0642
#: O2 mass fraction of ambient air, x_O2,amb of Eq. (1) (the controller node's and the calibration's).
X_O2_AMB: float = 0.2314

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
    return p_ivc * volume_ratio(soi_cad, geometry) ** kc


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
    return t_ivc * volume_ratio(soi_cad, geometry) ** (kc - 1.0)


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
