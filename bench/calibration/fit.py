"""Calibrate the control-oriented model (Eqs. 1, 3, 4, 13) from a steady-state sweep table.

Usage::

    python -m bench.calibration.fit DIR --out MODEL.yaml [--holdout 0.2] [--seed 0]

``DIR/sweep.csv`` is the table written by ``hil sweep`` (columns and units: :mod:`bench.calibration.table`,
which also reads it); a table with the same columns from a real engine's logs works as well. This module
reads only that table: it imports nothing from ``emulator``. The solver is :mod:`bench.calibration.solver`,
the parity plots :mod:`bench.calibration.plots`, the command line :mod:`bench.calibration.cli`, and the
model file is written by the controller's own :mod:`controller.model_file`.

Procedure
---------
1. Inputs are what the controller measures: N (rpm), P_im (kPa -> bar), T_im (K), phi, and EGR from
   Eq. (1) (:func:`controller.model.egr_from_o2`) on the measured intake/exhaust O2 mass fractions
   with the ambient fraction :data:`controller.model.X_O2_AMB`. SOI is the applied SOI the analyser reports.
2. Split by operating point (all six cylinders of a point go the same way): a fraction ``holdout``
   of the points, chosen by ``numpy.random.default_rng(seed)``, is held out for validation.
3. Per cylinder, Eq. (3) (c1..c7) is fitted to the TRUE T_IVC and Eq. (4) (c8, c9) to the TRUE
   P_IVC (SIM_TRUTH columns) by minimising the RMSE: log-linear least squares gives the start,
   a Levenberg-Marquardt (damped Gauss-Newton, Marquardt diagonal scaling, central-difference
   Jacobian) finishes. The Eq. (3) quadratic is fitted in a centred, scaled temperature and with
   the power-law factors normalised to the design centre, then converted to c1..c3.
4. The shared c10..c14, c16, c17, c18 and kc of Eq. (13) are fitted to the MEASURED CA50, with P_SOI,
   T_SOI from the fitted Eqs. (3)-(4) and the polytropic relation with kc, and ``X_d = EGR + X_r`` with
   ``X_r`` = the paper's mean 0.0642 (:data:`controller.model.X_R_MEAN`, the value the controller's
   laws use at run time, so the fit and the laws agree). Start: a grid over (kc, c14) with linear least
   squares of the KIM part on the measured SOC, then a log-linear fit of the burn term on CA50 - SOC;
   finish: Levenberg-Marquardt on the CA50 residuals stacked with ``soc_weight`` times the SOC
   residuals (measured SOC vs. the KIM part ``SOI + alpha x1``) of all training rows, kc bounded to
   :data:`KC_RANGE` (``kc = mid + half tanh(u)``). On the 288-point emulator sweep (held out):
   ``soc_weight = 0`` (CA50 alone, the paper's Eq. 13 criterion) gives CA50 RMSE 0.31 CAD but an
   unphysical ignition/burn split (SOC errors up to 3.9 CAD); 1 gives SOC RMSE 0.23 but CA50 RMSE 0.43;
   the default :data:`SOC_WEIGHT` = 0.2 gives CA50 0.35 and SOC 0.51 CAD, both close to the paper's
   Table 6 (CA50 std 0.45-0.48, SOC std 0.43-0.44), and the feedforward law, which inherits the CA50
   error as its steady-state error, needs the CA50 accuracy. The paper used batch gradient descent on
   the RMSE; LM reaches a lower RMSE in far fewer iterations.
5. Units of the written file: EGR as a fraction, pressure in bar. With EGR in percent the factor
   ``(1 + EGR)^c6`` spans 1..51 and has the wrong shape: on the 288-point emulator sweep the
   T_IVC RMSE is 1.6 K with percent against 0.35 K with a fraction (``1 + EGR`` is then the dilution
   ratio; ``c10 EGR + c11`` has terms of comparable size). The pressure unit does not change the fit
   (Eq. (4) is homogeneous in pressure; in Eqs. (3), (15) a unit change is absorbed by c1..c3 and
   c13); bar keeps ``P^c7``, ``P_SOI^c14`` and c13 of moderate size. The fits themselves run in
   centred/normalised parameters (Jacobian columns scaled by Marquardt's diagonal), so the file's
   unit choice only affects the final coefficients' magnitudes.

Outputs: the model YAML (schema of ``controller/models/paper.yaml``, header comment with the
command and the sweep's point count and seed, no date: the same table and seed give the same bytes),
``DIR/validation.json`` (held-out SOC and CA50 error std and max |error| per cylinder, CAD; SOC
predicted by the KIM part ``SOI + alpha x1``), ``DIR/parity_soc.png`` and ``DIR/parity_ca50.png``
(paper Figs. 4-5: prediction vs. table, +-1 CAD lines).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller import model as M

from .plots import parity_png
from .solver import FitInfo, bounded, levenberg_marquardt, lstsq_scaled, unbounded
from .table import DRIFT_LIMITS, REQUIRED_COLUMNS, SweepTable, read_sweep

__all__ = [
    "DRIFT_LIMITS",
    "KC_RANGE",
    "REQUIRED_COLUMNS",
    "SOC_WEIGHT",
    "UNITS",
    "X_O2_AMB",
    "CalibrationError",
    "calibrate",
    "fit_command",
    "main",
    "predict",
]

#: O2 mass fraction of ambient air used in Eq. (1) (the controller model's constant).
X_O2_AMB: float = M.X_O2_AMB
#: Units of the written model file (see the module docstring).
UNITS = M.ModelUnits(pressure="bar", speed="rpm", temperature="K", egr="fraction")

# Design centre used to normalise the Eq. (3) factors (conditioning only; it cancels in c1..c7).
_T0, _TS, _N0, _P0, _PHI0 = 318.0, 15.0, 1350.0, 2.2, 0.7


class CalibrationError(ValueError):
    """Bad calibration arguments (a bad sweep table raises :class:`.table.SweepTableError`)."""


# --------------------------------------------------------------------------------------------- Eq. (3), (4)


def _t_ivc_scaled(q: np.ndarray, t: SweepTable, e_u: np.ndarray, p_u: np.ndarray) -> np.ndarray:
    """Eq. (3) in the scaled parameters q = (a0, a1, a2, c4, c5, c6, c7)."""
    z = (t.t_im_K - _T0) / _TS
    poly = q[0] + q[1] * z + q[2] * z * z
    return (
        poly * (t.phi / _PHI0) ** q[3] * (t.speed_rpm / _N0) ** q[4] * (p_u / _P0) ** q[6] / (1 + e_u) ** q[5]
    )


def _q_to_c(q: np.ndarray) -> dict[str, float]:
    """Scaled Eq. (3) parameters -> c1..c7 of the paper's form."""
    a0, a1, a2, c4, c5, c6, c7 = (float(v) for v in q)
    k = _PHI0**-c4 * _N0**-c5 * _P0**-c7
    c1 = a2 / _TS**2
    c2 = a1 / _TS - 2.0 * a2 * _T0 / _TS**2
    c3 = a0 - a1 * _T0 / _TS + a2 * _T0**2 / _TS**2
    return {"c1": c1 * k, "c2": c2 * k, "c3": c3 * k, "c4": c4, "c5": c5, "c6": c6, "c7": c7}


def _fit_t_ivc(t: SweepTable, e_u: np.ndarray, p_u: np.ndarray) -> tuple[dict[str, float], FitInfo]:
    # Log-linear start: log T_IVC = b0 + a log(T_im/T0) + c4 log(phi/phi0) + c5 log(N/N0) + c7 log(P/P0)
    #                               - c6 log(1 + EGR)
    x = np.column_stack(
        [
            np.ones(len(t)), np.log(t.t_im_K / _T0), np.log(t.phi / _PHI0), np.log(t.speed_rpm / _N0),
            np.log(p_u / _P0), -np.log1p(e_u),
        ]
    )  # fmt: skip
    b = lstsq_scaled(x, np.log(t.t_ivc_K))
    zz = np.linspace(-1.5, 1.5, 31)
    poly0 = np.exp(b[0]) * ((_T0 + _TS * zz) / _T0) ** b[1]
    a = np.polynomial.polynomial.polyfit(zz, poly0, 2)
    q0 = np.array([a[0], a[1], a[2], b[2], b[3], b[5], b[4]])
    q, info = levenberg_marquardt(lambda q: _t_ivc_scaled(q, t, e_u, p_u) - t.t_ivc_K, q0)
    return _q_to_c(q), info


def _fit_p_ivc(t: SweepTable) -> tuple[dict[str, float], FitInfo]:
    # Eq. (4) is homogeneous in pressure: P_IVC / P_im = T_im^c8 N^c9 whatever the pressure unit.
    x = np.column_stack([np.log(t.t_im_K), np.log(t.speed_rpm)])
    c0 = lstsq_scaled(x, np.log(t.p_ivc_bar / t.p_im_bar))
    c, info = levenberg_marquardt(
        lambda c: t.t_im_K ** c[0] * t.speed_rpm ** c[1] * t.p_im_bar - t.p_ivc_bar, c0
    )
    return {"c8": float(c[0]), "c9": float(c[1])}, info


# --------------------------------------------------------------------------------------------- Eq. (13)


@dataclass(frozen=True)
class _Inputs13:
    """Per-row inputs of Eq. (13): fitted T_IVC (K), P_IVC (model pressure unit), V_IVC/V_SOI."""

    t: SweepTable
    t_ivc: np.ndarray
    p_ivc_u: np.ndarray
    e_u: np.ndarray
    vr: np.ndarray
    x_d: np.ndarray


#: Physical range of the polytropic exponent IVC -> SOI; kc is nearly unidentifiable from CA50 alone
#: (c13, c14 compensate), so it is bounded (kc = mid + half tanh(u)) instead of drifting below 1.
KC_RANGE: tuple[float, float] = (1.20, 1.40)
#: Weight of the SOC residuals next to the CA50 residuals in the Eq. (13) fit (see step 4).
SOC_WEIGHT = 0.2


def _kim(theta: np.ndarray, d: _Inputs13) -> np.ndarray:
    """Ignition-delay term alpha x1 (CAD); theta = (log c11, c10/c11, c12, c13/1e3, c14, u(kc))."""
    l11, r, c12, c13k, c14, u = theta
    kc = bounded(float(u), *KC_RANGE)
    p_soi = d.p_ivc_u * d.vr**kc
    t_soi = d.t_ivc * d.vr ** (kc - 1.0)
    arg = np.clip(1e3 * c13k * p_soi**c14 / t_soi, -50.0, 50.0)
    return np.exp(l11) * (1.0 + r * d.e_u) * d.t.speed_rpm * d.t.phi ** (-c12) * np.exp(arg)


def _burn(beta: np.ndarray, d: _Inputs13) -> np.ndarray:
    """Burn term beta x2 (CAD); beta = (log c18, c16, c17)."""
    return np.exp(beta[0]) * (1.0 + d.x_d) ** beta[1] * d.t.phi ** beta[2]


def _fit_ca50(d: _Inputs13, soc_weight: float) -> tuple[dict[str, float], dict[str, FitInfo]]:
    t = d.t
    delay = np.maximum(t.soc_cad - t.soi_cad, 1e-3)
    y = np.log(delay / t.speed_rpm)
    best: tuple[float, np.ndarray] | None = None
    for kc in np.round(np.arange(KC_RANGE[0] + 0.0125, KC_RANGE[1], 0.025), 4):
        p_soi = d.p_ivc_u * d.vr**kc
        t_soi = d.t_ivc * d.vr ** (kc - 1.0)
        for c14 in np.round(np.arange(-2.0, 0.5001, 0.125), 4):
            x = np.column_stack([np.ones(len(t)), d.e_u, -np.log(t.phi), p_soi**c14 / t_soi])
            b = lstsq_scaled(x, y)
            sse = float(np.sum((x @ b - y) ** 2))
            if best is None or sse < best[0]:
                best = (sse, np.array([b[0], b[1], b[2], b[3] / 1e3, c14, unbounded(float(kc), *KC_RANGE)]))
    assert best is not None
    theta, info_soc = levenberg_marquardt(lambda th: t.soi_cad + _kim(th, d) - t.soc_cad, best[1])
    burn = np.maximum(t.ca50_cad - t.soc_cad, 1e-3)
    xb = np.column_stack([np.ones(len(t)), np.log1p(d.x_d), np.log(t.phi)])
    beta0 = lstsq_scaled(xb, np.log(burn))
    beta, info_bd = levenberg_marquardt(lambda b: _burn(b, d) - burn, beta0)
    p0 = np.concatenate([theta, beta])

    def residual(p: np.ndarray) -> np.ndarray:
        soc = t.soi_cad + _kim(p[:6], d)
        return np.concatenate([soc + _burn(p[6:], d) - t.ca50_cad, soc_weight * (soc - t.soc_cad)])

    p, info = levenberg_marquardt(residual, p0, max_iter=400)
    l11, r, c12, c13k, c14, u, l18, c16, c17 = (float(v) for v in p)
    kc = bounded(u, *KC_RANGE)
    c11 = math.exp(l11)
    coeffs = {
        "c10": c11 * r, "c11": c11, "c12": c12, "c13": 1e3 * c13k, "c14": c14,
        "c16": c16, "c17": c17, "c18": math.exp(l18), "kc": kc,
    }  # fmt: skip
    return coeffs, {"soc_start": info_soc, "burn_start": info_bd, "ca50": info}


# --------------------------------------------------------------------------------------------- prediction


def _volume_ratio(soi: np.ndarray) -> np.ndarray:
    """V_IVC / V_SOI (-) at each SOI (CAD aTDC) by the controller's own slider-crank geometry."""
    return np.array([M.volume_ratio(float(s)) for s in soi])


def predict(model: M.ControlModel, t: SweepTable, x_r: float = M.X_R_MEAN) -> dict[str, np.ndarray]:
    """Evaluate the model row by row with :mod:`controller.model` (the controller's own code).

    Parameters
    ----------
    model : ControlModel
        Coefficients.
    t : SweepTable
        Rows (measured inputs and applied SOI).
    x_r : float
        Residual fraction in X_d (-).

    Returns
    -------
    dict
        ``t_ivc_K`` (K), ``p_ivc_bar`` (bar), ``soc_cad`` (SOI + alpha x1, CAD aTDC) and ``ca50_cad``
        (Eq. (13), CAD aTDC), arrays aligned with ``t``.
    """
    out: dict[str, list[float]] = {"t_ivc_K": [], "p_ivc_bar": [], "soc_cad": [], "ca50_cad": []}
    for i in range(len(t)):
        soi = float(t.soi_cad[i])
        s = M.model_states(
            model, int(t.cylinder[i]), soi, speed_rpm=float(t.speed_rpm[i]), p_im_bar=float(t.p_im_bar[i]),
            t_im_K=float(t.t_im_K[i]), egr=float(t.egr[i]), phi=float(t.phi[i]), x_r=x_r,
        )  # fmt: skip
        out["t_ivc_K"].append(s.t_ivc_K)
        out["p_ivc_bar"].append(s.p_ivc_bar)
        out["soc_cad"].append(soi + s.alpha * s.x1)
        out["ca50_cad"].append(soi + s.alpha * s.x1 + s.beta * s.x2)
    return {k: np.array(v) for k, v in out.items()}


# --------------------------------------------------------------------------------------------- calibrate


def _split(points: np.ndarray, holdout: float, seed: int) -> np.ndarray:
    unique = np.unique(points)
    rng = np.random.default_rng(seed)
    n_hold = int(round(holdout * unique.size))
    if holdout > 0:
        n_hold = min(max(n_hold, 1), unique.size - 1)
    held = np.sort(rng.permutation(unique)[:n_hold])
    return np.isin(points, held)


def _sweep_meta(sweep_dir: Path, table: SweepTable) -> str:
    meta_path = sweep_dir / "sweep.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        return (
            f"sweep: {meta['points']} operating points x 6 cylinders, sweep seed {meta['seed']}, "
            f"{meta.get('duration_s', '?')} s per point averaged over the last {meta.get('window_s', '?')} s"
        )
    except (OSError, ValueError, KeyError, TypeError):
        return f"sweep: {np.unique(table.point).size} operating points (no sweep.json: seed unknown)"


#: The program's name when run as a module (``hil`` passes ``hil calibrate``).
FIT_PROG = "python -m bench.calibration.fit"


def fit_command(
    sweep_dir: str | Path, out_model: str | Path, holdout: float, seed: int, soc_weight: float = SOC_WEIGHT
) -> str:
    """The ``python -m bench.calibration.fit`` command line that repeats a calibration (model header)."""
    return (
        f"python -m bench.calibration.fit {sweep_dir} --out {out_model} --holdout {holdout:g} --seed {seed}"
        + (f" --soc-weight {soc_weight:g}" if soc_weight != SOC_WEIGHT else "")
    )


def _check_args(holdout: float, seed: int, soc_weight: float) -> None:
    if isinstance(holdout, bool) or not isinstance(holdout, int | float) or not 0.0 <= holdout < 1.0:
        raise CalibrationError(f"holdout: expected a fraction 0 <= holdout < 1, but got {holdout!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CalibrationError(f"seed: expected a non-negative integer, but got {seed!r}")
    if not (math.isfinite(soc_weight) and 0.0 <= soc_weight <= 100.0):
        raise CalibrationError(f"soc_weight: expected 0..100, but got {soc_weight!r}")


def _fit_model(train: SweepTable, soc_weight: float, csv_path: Path) -> tuple[M.ControlModel, dict[str, int]]:
    """Eqs. (3), (4) per cylinder, then Eq. (13) shared on the training rows; LM iterations per fit."""
    p_factor = UNITS.pressure_from_bar(1.0)
    e_factor = UNITS.egr_from_fraction(1.0)
    cylinders: list[M.CylinderCoefficients] = []
    iterations: dict[str, int] = {}
    for c in M.CYLINDERS:
        tc = train.subset(train.cylinder == c)
        if len(tc) < 12:
            raise CalibrationError(f"{csv_path}: cylinder {c}: {len(tc)} training rows, need 12")
        ct, it_t = _fit_t_ivc(tc, tc.egr * e_factor, tc.p_im_bar * p_factor)
        cp, it_p = _fit_p_ivc(tc)
        cylinders.append(M.CylinderCoefficients(**ct, **cp))
        iterations[f"t_ivc_{c}"] = it_t.iterations
        iterations[f"p_ivc_{c}"] = it_p.iterations

    pre = M.ControlModel(
        units=UNITS,
        cylinders=tuple(cylinders),
        combustion=M.CombustionCoefficients(c10=0, c11=1, c12=0, c13=0, c14=0, c16=0, c17=0, c18=0, kc=1.3),
    )
    ivc = predict(pre, train)
    inputs = _Inputs13(
        t=train,
        t_ivc=ivc["t_ivc_K"],
        p_ivc_u=ivc["p_ivc_bar"] * p_factor,
        e_u=train.egr * e_factor,
        vr=_volume_ratio(train.soi_cad),
        x_d=train.egr + M.X_R_MEAN,
    )
    comb, infos = _fit_ca50(inputs, float(soc_weight))
    iterations.update({k: v.iterations for k, v in infos.items()})
    return M.ControlModel(
        units=UNITS, cylinders=tuple(cylinders), combustion=M.CombustionCoefficients(**comb)
    ), iterations


def _header(command: str, meta: str, n_train: int, n_hold: int, seed: int, soc_weight: float) -> list[str]:
    return [
        "Control-oriented CA50 model (Sui, Hall & Kapadia Eqs. 1, 3, 4, 13), calibrated on the emulator.",
        "Schema: see controller/models/paper.yaml. Generated file: do not edit, regenerate with",
        f"  {command}",
        meta + ";",
        f"fit on {n_train} points, {n_hold} held out (split seed {seed}).",
        "Eq. 3 fitted to the true T_IVC, Eq. 4 to the true P_IVC (per cylinder), Eq. 13 (shared) by",
        f"Levenberg-Marquardt to the measured CA50 and SOC (SOC residual weight {soc_weight:g}), "
        f"kc bounded to {KC_RANGE[0]:g}..{KC_RANGE[1]:g};",
        f"EGR from Eq. 1 (ambient O2 mass fraction {X_O2_AMB}), X_d = EGR + X_r with X_r = {M.X_R_MEAN}.",
        "Units: pressure bar, EGR fraction (why: see the docstring of bench/calibration/fit.py).",
    ]


def _validation(pred: dict[str, np.ndarray], table: SweepTable, hold: np.ndarray) -> dict[str, Any]:
    """Held-out (or, without a hold-out, all) SOC and CA50 error std and max |error| per cylinder, CAD."""
    cylinders = []
    eval_mask = hold if hold.any() else np.ones(len(table), dtype=bool)
    for c in M.CYLINDERS:
        sel = eval_mask & (table.cylinder == c)
        e_soc = pred["soc_cad"][sel] - table.soc_cad[sel]
        e_ca50 = pred["ca50_cad"][sel] - table.ca50_cad[sel]
        cylinders.append(
            {
                "cylinder": c,
                "soc_std": round(float(np.std(e_soc)), 4),
                "soc_max": round(float(np.max(np.abs(e_soc))), 4),
                "ca50_std": round(float(np.std(e_ca50)), 4),
                "ca50_max": round(float(np.max(np.abs(e_ca50))), 4),
            }
        )
    return {"cylinders": cylinders}


def _rmse(pred: dict[str, np.ndarray], table: SweepTable, hold: np.ndarray) -> dict[str, dict[str, float]]:
    """Training and held-out RMSE of T_IVC (K), P_IVC (bar), SOC and CA50 (CAD)."""

    def rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
        return round(float(np.sqrt(np.mean((a[mask] - b[mask]) ** 2))), 6) if mask.any() else math.nan

    measured = {"t_ivc_K": table.t_ivc_K, "p_ivc_bar": table.p_ivc_bar,
                "soc_cad": table.soc_cad, "ca50_cad": table.ca50_cad}  # fmt: skip
    return {
        k: {"train": rmse(pred[k], m, ~hold), "holdout": rmse(pred[k], m, hold)} for k, m in measured.items()
    }


def calibrate(
    sweep_dir: str | Path,
    out_model: str | Path,
    *,
    holdout: float = 0.2,
    seed: int = 0,
    soc_weight: float = SOC_WEIGHT,
    command: str | None = None,
) -> dict[str, Any]:
    """Fit Eqs. (3), (4) per cylinder and Eq. (13) shared, validate on held-out points, write outputs.

    Parameters
    ----------
    sweep_dir : str or Path
        Directory with ``sweep.csv``; ``validation.json`` and the parity plots are written there.
    out_model : str or Path
        Model YAML to write (schema of ``controller/models/paper.yaml``).
    holdout : float
        Fraction of operating points held out for validation, 0 <= holdout < 1 (0: validate on the
        training set).
    seed : int
        Seed of the hold-out split (non-negative).
    soc_weight : float
        Weight of the SOC residuals (measured SOC vs. ``SOI + alpha x1``) stacked with the CA50
        residuals in the Eq. (13) fit (>= 0). 0 fits CA50 alone: its RMSE drops a little but the
        ignition/burn split becomes unphysical (SOC errors of 2-4 CAD); 1 minimises the sum of the
        two mean squared errors and keeps the KIM term a usable SOC model (paper Table 6, Fig. 4).
    command : str, optional
        Command line recorded in the model file's header (default: :func:`fit_command`).

    Returns
    -------
    dict
        ``model`` (path), ``validation`` (the validation.json content), ``rmse`` (training and
        held-out RMSE: T_IVC K, P_IVC bar, SOC and CA50 CAD), ``points`` (training/held-out counts),
        ``iterations`` (LM iterations per fit), ``x_r`` (residual fraction used), ``units``,
        ``unsettled_points`` (points whose drift columns exceed :data:`DRIFT_LIMITS`; kept in the fit).

    Raises
    ------
    CalibrationError
        Bad arguments.
    SweepTableError
        Bad sweep directory or table.
    """
    _check_args(holdout, seed, soc_weight)
    sweep_dir = Path(sweep_dir)
    out_model = Path(out_model)
    table = read_sweep(sweep_dir)
    hold = _split(table.point, float(holdout), seed)
    if holdout == 0:
        hold = np.zeros(len(table), dtype=bool)
    fitted, iterations = _fit_model(table.subset(~hold), soc_weight, sweep_dir / "sweep.csv")

    # Write, then validate the file as written (coefficients exactly as the controller will load them).
    n_points = np.unique(table.point).size
    n_hold = np.unique(table.point[hold]).size
    cmd = command or fit_command(sweep_dir, out_model, holdout, seed, soc_weight)
    header = _header(cmd, _sweep_meta(sweep_dir, table), n_points - n_hold, n_hold, seed, soc_weight)
    description = f"Calibrated on an emulator sweep ({n_points} points) by bench.calibration.fit"
    M.write_model(out_model, dataclasses.replace(fitted, description=description), header)
    model = M.load_model(out_model)

    pred = predict(model, table)
    validation = _validation(pred, table, hold)
    (sweep_dir / "validation.json").write_text(json.dumps(validation, indent=2) + "\n", encoding="utf-8")
    parity_png(sweep_dir / "parity_soc.png", "SOC: model (SOI + alpha x1) vs. sweep", "SOC",
               table.cylinder, pred["soc_cad"], table.soc_cad, hold)  # fmt: skip
    parity_png(sweep_dir / "parity_ca50.png", "CA50: model (Eq. 13) vs. sweep", "CA50",
               table.cylinder, pred["ca50_cad"], table.ca50_cad, hold)  # fmt: skip
    return {
        "model": str(out_model),
        "validation": validation,
        "rmse": _rmse(pred, table, hold),
        "points": {"train": int(n_points - n_hold), "holdout": int(n_hold)},
        "iterations": iterations,
        "x_r": M.X_R_MEAN,
        "units": {"pressure": UNITS.pressure, "egr": UNITS.egr},
        "unsettled_points": int(np.unique(table.point[table.unsettled]).size),
    }


def main(argv: Sequence[str] | None = None, *, prog: str = FIT_PROG, debug: bool = False) -> int:
    """``python -m bench.calibration.fit``: :func:`bench.calibration.cli.fit_main` (0, or 2 on bad input)."""
    from .cli import fit_main

    return fit_main(argv, prog=prog, debug=debug)


if __name__ == "__main__":
    sys.exit(main())
