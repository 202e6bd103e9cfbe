"""Calibrate the control-oriented model (Eqs. 1, 3, 4, 13) from a steady-state sweep table.

Usage::

    python -m bench.calibration.fit DIR --out MODEL.yaml [--holdout 0.2] [--seed 0]

``DIR/sweep.csv`` is the table written by ``hil sweep`` (columns and units documented in
``bench/calibration/sweep.py``); a table with the same columns from a real engine's logs works as well.
This module reads only that table: it imports nothing from ``emulator``.

Procedure
---------
1. Inputs are what the controller measures: N (rpm), P_im (kPa -> bar), T_im (K), phi, and EGR from
   Eq. (1) on the measured intake/exhaust O2 mass fractions with the ambient fraction
   :data:`X_O2_AMB` (the controller node's constant). SOI is the applied SOI the analyser reports.
2. Split by operating point (all six cylinders of a point go the same way): a fraction ``holdout``
   of the points, chosen by ``numpy.random.default_rng(seed)``, is held out for validation.
3. Per cylinder, Eq. (3) (c1..c7) is fitted to the TRUE T_IVC and Eq. (4) (c8, c9) to the TRUE
   P_IVC (SIM_TRUTH columns) by minimising the RMSE: log-linear least squares gives the start,
   a Levenberg-Marquardt (damped Gauss-Newton, Marquardt diagonal scaling, central-difference
   Jacobian) finishes. The Eq. (3) quadratic is fitted in a centred, scaled temperature and with
   the power-law factors normalised to the design centre, then converted to c1..c3.
4. The shared c10..c14, c16, c17, c18 and kc of Eq. (13) are fitted to the MEASURED CA50, with
   P_SOI, T_SOI from the fitted Eqs. (3)-(4) and the polytropic relation with kc, and
   ``X_d = EGR + X_r`` with ``X_r`` = the paper's mean 0.0642 (:data:`controller.model.X_R_MEAN`, the
   value the controller's laws use at run time, so the fit and the laws agree). Start: a grid over
   (kc, c14) with linear least squares of the KIM part on the measured SOC, then a log-linear fit of
   the burn term on CA50 - SOC; finish: Levenberg-Marquardt on the CA50 residuals stacked with
   ``soc_weight`` times the SOC residuals (measured SOC vs. the KIM part ``SOI + alpha x1``) of all
   training rows, kc bounded to :data:`KC_RANGE`. On the 288-point emulator sweep (held out):
   ``soc_weight = 0`` (CA50 alone, the paper's Eq. 13 criterion) gives CA50 RMSE 0.31 CAD but an
   unphysical ignition/burn split (SOC errors up to 3.9 CAD); 1 gives SOC RMSE 0.23 but CA50 RMSE
   0.43; the default :data:`SOC_WEIGHT` = 0.2 gives CA50 0.35 and SOC 0.51 CAD, both close to the
   paper's Table 6 (CA50 std 0.45-0.48, SOC std 0.43-0.44), and the feedforward law, which inherits
   the CA50 error as its steady-state error, needs the CA50 accuracy. The paper used batch gradient
   descent on the RMSE; LM reaches a lower RMSE in far fewer iterations.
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

import argparse
import csv
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller import model as M

__all__ = [
    "REQUIRED_COLUMNS",
    "X_O2_AMB",
    "CalibrationError",
    "SweepTable",
    "calibrate",
    "levenberg_marquardt",
    "main",
    "read_sweep",
]

#: O2 mass fraction of ambient air used in Eq. (1) (same as the controller node).
X_O2_AMB: float = 0.2314
#: Columns of sweep.csv this step reads.
REQUIRED_COLUMNS: tuple[str, ...] = (
    "point", "cylinder", "speed_rpm", "p_im_kpa", "t_im_K", "x_o2_im", "x_o2_em", "phi",
    "soi_cad", "ca50_cad", "soc_cad", "t_ivc_K_true", "p_ivc_bar_true",
)  # fmt: skip
#: Optional steadiness columns of the sweep and the drift above which a point counts as unsettled.
DRIFT_LIMITS: dict[str, float] = {"p_im_drift_kpa": 1.0, "ca50_drift_cad": 0.1}
#: Units of the written model file (see the module docstring).
UNITS = M.ModelUnits(pressure="bar", speed="rpm", temperature="K", egr="fraction")

# Design centre used to normalise the Eq. (3) factors (conditioning only; it cancels in c1..c7).
_T0, _TS, _N0, _P0, _PHI0 = 318.0, 15.0, 1350.0, 2.2, 0.7


class CalibrationError(ValueError):
    """The sweep directory or table is missing, empty or malformed; one line naming the file."""


# --------------------------------------------------------------------------------------------- table


@dataclass(frozen=True)
class SweepTable:
    """The sweep rows the fit uses, as arrays (one entry per point and cylinder).

    Attributes
    ----------
    point, cylinder : numpy.ndarray of int
        Design index and cylinder number (1..6).
    speed_rpm, p_im_bar, t_im_K, phi, egr : numpy.ndarray
        Measured inputs: rpm, bar absolute, K, -, EGR fraction from Eq. (1).
    soi_cad, ca50_cad, soc_cad : numpy.ndarray
        Applied SOI, measured CA50 and SOC, CAD aTDC.
    t_ivc_K, p_ivc_bar : numpy.ndarray
        True T_IVC (K) and P_IVC (bar absolute).
    unsettled : numpy.ndarray of bool
        The row's optional drift columns exceed :data:`DRIFT_LIMITS` (not at steady state).
    """

    point: np.ndarray
    cylinder: np.ndarray
    speed_rpm: np.ndarray
    p_im_bar: np.ndarray
    t_im_K: np.ndarray
    phi: np.ndarray
    egr: np.ndarray
    soi_cad: np.ndarray
    ca50_cad: np.ndarray
    soc_cad: np.ndarray
    t_ivc_K: np.ndarray
    p_ivc_bar: np.ndarray
    unsettled: np.ndarray

    def subset(self, mask: np.ndarray) -> SweepTable:
        """Rows where ``mask`` is true."""
        return SweepTable(**{k: getattr(self, k)[mask] for k in self.__dataclass_fields__})

    def __len__(self) -> int:
        return int(self.point.size)


def read_sweep(sweep_dir: str | Path) -> SweepTable:
    """Read and check ``sweep_dir/sweep.csv``.

    Rows with a non-finite value in a required column (e.g. a misfiring point) are dropped.

    Parameters
    ----------
    sweep_dir : str or Path
        Directory holding ``sweep.csv`` (columns in :data:`REQUIRED_COLUMNS`, units in the sweep).

    Returns
    -------
    SweepTable

    Raises
    ------
    CalibrationError
        Missing directory or file, empty table, missing columns, non-numeric values, bad cylinder
        numbers, or too few usable rows; the message names the file and the problem.
    """
    d = Path(sweep_dir)
    if not d.is_dir():
        raise CalibrationError(f"{d}: not a directory (expected a sweep directory with sweep.csv)")
    path = d / "sweep.csv"
    if not path.is_file():
        raise CalibrationError(f"{path}: missing (run `hil sweep --out {d}` first)")
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            body = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CalibrationError(f"{path}: unreadable: {exc}") from exc
    if not header:
        raise CalibrationError(f"{path}: empty (no header line)")
    header = [h.strip() for h in header]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise CalibrationError(f"{path}: missing column(s) {', '.join(missing)}")
    body = [row for row in body if any(cell.strip() for cell in row)]
    if not body:
        raise CalibrationError(f"{path}: no data rows")
    idx = [header.index(c) for c in REQUIRED_COLUMNS]
    data = np.empty((len(body), len(idx)))
    for i, row in enumerate(body):
        if len(row) != len(header):
            raise CalibrationError(f"{path}: line {i + 2}: expected {len(header)} fields, but got {len(row)}")
        for j, k in enumerate(idx):
            try:
                data[i, j] = float(row[k])
            except ValueError:
                raise CalibrationError(
                    f"{path}: line {i + 2}: column {REQUIRED_COLUMNS[j]}: "
                    f"expected a number, but got {row[k]!r}"
                ) from None
    col = {c: data[:, j] for j, c in enumerate(REQUIRED_COLUMNS)}
    unsettled = np.zeros(len(body), dtype=bool)
    for name, limit in DRIFT_LIMITS.items():
        if name in header:
            k = header.index(name)
            drift = np.array([_float_or_nan(row[k]) for row in body])
            unsettled |= np.abs(drift) > limit
    cyl = col["cylinder"]
    if not np.all(np.isin(cyl, M.CYLINDERS)):
        bad = cyl[~np.isin(cyl, M.CYLINDERS)][0]
        raise CalibrationError(f"{path}: column cylinder: expected 1..6, but got {bad:g}")
    den = X_O2_AMB - col["x_o2_em"]
    with np.errstate(divide="ignore", invalid="ignore"):
        egr = np.where(np.abs(den) > 1e-9, (X_O2_AMB - col["x_o2_im"]) / den, np.nan)  # Eq. (1)
    ok = np.all(np.isfinite(data), axis=1) & np.isfinite(egr)
    ok &= (col["speed_rpm"] > 0) & (col["p_im_kpa"] > 0) & (col["t_im_K"] > 0) & (col["phi"] > 0)
    ok &= (col["t_ivc_K_true"] > 0) & (col["p_ivc_bar_true"] > 0)
    table = SweepTable(
        point=col["point"].astype(int),
        cylinder=cyl.astype(int),
        speed_rpm=col["speed_rpm"],
        p_im_bar=col["p_im_kpa"] / 100.0,
        t_im_K=col["t_im_K"],
        phi=col["phi"],
        egr=egr,
        soi_cad=col["soi_cad"],
        ca50_cad=col["ca50_cad"],
        soc_cad=col["soc_cad"],
        t_ivc_K=col["t_ivc_K_true"],
        p_ivc_bar=col["p_ivc_bar_true"],
        unsettled=unsettled,
    ).subset(ok)
    for c in M.CYLINDERS:
        n = int(np.sum(table.cylinder == c))
        if n < 12:
            raise CalibrationError(
                f"{path}: cylinder {c}: {n} usable rows, need at least 12 to fit Eqs. (3)-(4)"
            )
    return table


def _float_or_nan(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


# --------------------------------------------------------------------------------------------- solver


@dataclass(frozen=True)
class FitInfo:
    """Result of :func:`levenberg_marquardt`: iterations, final RMSE and whether it converged."""

    iterations: int
    rmse: float
    converged: bool


def levenberg_marquardt(
    fun: Callable[[np.ndarray], np.ndarray],
    p0: np.ndarray,
    *,
    max_iter: int = 200,
    ftol: float = 1e-12,
    xtol: float = 1e-12,
) -> tuple[np.ndarray, FitInfo]:
    """Minimise ``sum(fun(p)**2)`` by Levenberg-Marquardt (numpy only, deterministic).

    Damped Gauss-Newton steps ``(J^T J + lam diag(J^T J)) dp = -J^T r`` with a central-difference
    Jacobian; ``lam`` shrinks after an accepted step and grows after a rejected one.

    Parameters
    ----------
    fun : callable
        Residual vector of the parameters (any units; the RMSE is in the residual's unit).
    p0 : numpy.ndarray
        Start parameters.
    max_iter : int
        Maximum number of accepted or rejected steps.
    ftol, xtol : float
        Stop when the relative cost decrease or the relative step falls below these.

    Returns
    -------
    p : numpy.ndarray
        Parameters at the minimum found.
    info : FitInfo
    """
    p = np.asarray(p0, dtype=float).copy()
    r = fun(p)
    cost = float(r @ r)
    lam = 1e-3
    converged = False
    it = 0
    jac = _jacobian(fun, p)
    for it in range(1, max_iter + 1):  # noqa: B007
        a = jac.T @ jac
        g = jac.T @ r
        diag = np.maximum(np.diag(a), 1e-12 * max(1.0, float(np.max(np.diag(a)))))
        try:
            dp = np.linalg.solve(a + lam * np.diag(diag), -g)
        except np.linalg.LinAlgError:
            lam *= 10.0
            continue
        p_new = p + dp
        r_new = fun(p_new)
        cost_new = float(r_new @ r_new) if np.all(np.isfinite(r_new)) else math.inf
        if cost_new < cost:
            small_f = (cost - cost_new) <= ftol * cost
            small_x = float(np.linalg.norm(dp)) <= xtol * (float(np.linalg.norm(p)) + xtol)
            p, r, cost = p_new, r_new, cost_new
            lam = max(lam / 3.0, 1e-12)
            if small_f or small_x:
                converged = True
                break
            jac = _jacobian(fun, p)
        else:
            lam *= 4.0
            if lam > 1e12:
                converged = True  # no downhill step left at machine precision
                break
    return p, FitInfo(iterations=it, rmse=math.sqrt(cost / max(1, r.size)), converged=converged)


def _jacobian(fun: Callable[[np.ndarray], np.ndarray], p: np.ndarray) -> np.ndarray:
    cols = []
    for i in range(p.size):
        h = 1e-6 * max(1.0, abs(float(p[i])))
        pp, pm = p.copy(), p.copy()
        pp[i] += h
        pm[i] -= h
        cols.append((fun(pp) - fun(pm)) / (2.0 * h))
    return np.column_stack(cols)


def _lstsq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    x = np.linalg.lstsq(a / scale, b, rcond=None)[0]
    return x / scale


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
    b = _lstsq(x, np.log(t.t_ivc_K))
    zz = np.linspace(-1.5, 1.5, 31)
    poly0 = np.exp(b[0]) * ((_T0 + _TS * zz) / _T0) ** b[1]
    a = np.polynomial.polynomial.polyfit(zz, poly0, 2)
    q0 = np.array([a[0], a[1], a[2], b[2], b[3], b[5], b[4]])
    q, info = levenberg_marquardt(lambda q: _t_ivc_scaled(q, t, e_u, p_u) - t.t_ivc_K, q0)
    return _q_to_c(q), info


def _fit_p_ivc(t: SweepTable) -> tuple[dict[str, float], FitInfo]:
    # Eq. (4) is homogeneous in pressure: P_IVC / P_im = T_im^c8 N^c9 whatever the pressure unit.
    x = np.column_stack([np.log(t.t_im_K), np.log(t.speed_rpm)])
    c0 = _lstsq(x, np.log(t.p_ivc_bar / t.p_im_bar))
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
_KC_MID, _KC_HALF = (KC_RANGE[0] + KC_RANGE[1]) / 2.0, (KC_RANGE[1] - KC_RANGE[0]) / 2.0


def _kc(u: float) -> float:
    return _KC_MID + _KC_HALF * math.tanh(u)


def _kc_inv(kc: float) -> float:
    return math.atanh(min(max((kc - _KC_MID) / _KC_HALF, -0.999), 0.999))


def _kim(theta: np.ndarray, d: _Inputs13) -> np.ndarray:
    """Ignition-delay term alpha x1 (CAD); theta = (log c11, c10/c11, c12, c13/1e3, c14, u(kc))."""
    l11, r, c12, c13k, c14, u = theta
    kc = _kc(float(u))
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
            b = _lstsq(x, y)
            sse = float(np.sum((x @ b - y) ** 2))
            if best is None or sse < best[0]:
                best = (sse, np.array([b[0], b[1], b[2], b[3] / 1e3, c14, _kc_inv(float(kc))]))
    assert best is not None
    theta, info_soc = levenberg_marquardt(lambda th: t.soi_cad + _kim(th, d) - t.soc_cad, best[1])
    burn = np.maximum(t.ca50_cad - t.soc_cad, 1e-3)
    xb = np.column_stack([np.ones(len(t)), np.log1p(d.x_d), np.log(t.phi)])
    beta0 = _lstsq(xb, np.log(burn))
    beta, info_bd = levenberg_marquardt(lambda b: _burn(b, d) - burn, beta0)
    p0 = np.concatenate([theta, beta])

    def residual(p: np.ndarray) -> np.ndarray:
        soc = t.soi_cad + _kim(p[:6], d)
        return np.concatenate([soc + _burn(p[6:], d) - t.ca50_cad, soc_weight * (soc - t.soc_cad)])

    p, info = levenberg_marquardt(residual, p0, max_iter=400)
    l11, r, c12, c13k, c14, u, l18, c16, c17 = (float(v) for v in p)
    kc = _kc(u)
    c11 = math.exp(l11)
    coeffs = {
        "c10": c11 * r, "c11": c11, "c12": c12, "c13": 1e3 * c13k, "c14": c14,
        "c16": c16, "c17": c17, "c18": math.exp(l18), "kc": kc,
    }  # fmt: skip
    return coeffs, {"soc_start": info_soc, "burn_start": info_bd, "ca50": info}


# --------------------------------------------------------------------------------------------- prediction


def _volume_ratio(soi: np.ndarray) -> np.ndarray:
    g = M.PAPER_GEOMETRY
    v_ivc = M.cylinder_volume_m3(g.ivc_cad, g)
    return np.array([v_ivc / M.cylinder_volume_m3(float(s), g) for s in soi])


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


# --------------------------------------------------------------------------------------------- outputs


def _num(x: float) -> str:
    """YAML 1.1 float that PyYAML reads back as a float (mantissa with a dot, signed exponent)."""
    return format(float(x), ".9e")


def _model_yaml(
    cyl: dict[int, dict[str, float]], comb: dict[str, float], header: Sequence[str], description: str
) -> str:
    lines = [f"# {h}".rstrip() for h in header]
    lines += [
        f"description: {json.dumps(description)}",
        "units:",
        f"  pressure: {UNITS.pressure}",
        f"  speed: {UNITS.speed}",
        f"  temperature: {UNITS.temperature}",
        f"  egr: {UNITS.egr}",
        "cylinders:",
    ]
    for c in M.CYLINDERS:
        inner = ", ".join(f"{k}: {_num(v)}" for k, v in cyl[c].items())
        lines.append(f"  {c}: {{{inner}}}")
    lines.append("combustion:")
    lines += [f"  {k}: {_num(v)}" for k, v in comb.items()]
    return "\n".join(lines) + "\n"


def _parity_png(path: Path, title: str, quantity: str, table: SweepTable, pred: np.ndarray,
                meas: np.ndarray, hold: np.ndarray) -> None:  # fmt: skip
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 8), dpi=100)
    FigureCanvasAgg(fig)
    lo = float(np.floor(min(meas.min(), pred.min()))) - 1.0
    hi = float(np.ceil(max(meas.max(), pred.max()))) + 1.0
    for k, c in enumerate(M.CYLINDERS):
        ax = fig.add_subplot(2, 3, k + 1)
        sel = table.cylinder == c
        for mask, style in (
            (sel & ~hold, {"color": "0.6", "marker": ".", "label": "training"}),
            (sel & hold, {"color": "tab:red", "marker": "o", "label": "held out"}),
        ):
            ax.plot(meas[mask], pred[mask], linestyle="none", markersize=4, **style)
        ax.plot([lo, hi], [lo, hi], color="tab:blue", linewidth=1.0)
        for off in (-1.0, 1.0):
            ax.plot([lo, hi], [lo + off, hi + off], color="tab:blue", linewidth=1.0, linestyle="--")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_title(f"{chr(ord('a') + k)}) cylinder {c}")
        ax.set_xlabel(f"{quantity} from sweep (CAD aTDC)")
        ax.set_ylabel(f"predicted {quantity} (CAD aTDC)")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.07, top=0.91, wspace=0.3, hspace=0.3)
    fig.savefig(path, metadata={"Software": None})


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


def calibrate(
    sweep_dir: str | Path,
    out_model: str | Path,
    *,
    holdout: float = 0.2,
    seed: int = 0,
    soc_weight: float = 0.2,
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
        Command line recorded in the model file's header (default: the equivalent
        ``python -m bench.calibration.fit`` command).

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
        Bad sweep directory/table or arguments.
    """
    if isinstance(holdout, bool) or not isinstance(holdout, int | float) or not 0.0 <= holdout < 1.0:
        raise CalibrationError(f"holdout: expected a fraction 0 <= holdout < 1, but got {holdout!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CalibrationError(f"seed: expected a non-negative integer, but got {seed!r}")
    if not (math.isfinite(soc_weight) and 0.0 <= soc_weight <= 100.0):
        raise CalibrationError(f"soc_weight: expected 0..100, but got {soc_weight!r}")
    sweep_dir = Path(sweep_dir)
    out_model = Path(out_model)
    table = read_sweep(sweep_dir)
    hold = _split(table.point, float(holdout), seed)
    if holdout == 0:
        hold = np.zeros(len(table), dtype=bool)
    train = table.subset(~hold)
    p_factor = UNITS.pressure_from_bar(1.0)
    e_factor = UNITS.egr_from_fraction(1.0)

    cyl: dict[int, dict[str, float]] = {}
    iterations: dict[str, int] = {}
    for c in M.CYLINDERS:
        tc = train.subset(train.cylinder == c)
        if len(tc) < 12:
            raise CalibrationError(
                f"{sweep_dir / 'sweep.csv'}: cylinder {c}: {len(tc)} training rows, need 12"
            )
        ct, it_t = _fit_t_ivc(tc, tc.egr * e_factor, tc.p_im_bar * p_factor)
        cp, it_p = _fit_p_ivc(tc)
        cyl[c] = {**ct, **cp}
        iterations[f"t_ivc_{c}"] = it_t.iterations
        iterations[f"p_ivc_{c}"] = it_p.iterations

    pre = M.ControlModel(
        units=UNITS,
        cylinders=tuple(M.CylinderCoefficients(**cyl[c]) for c in M.CYLINDERS),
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

    # Write, then validate the file as written (coefficients exactly as the controller will load them).
    n_points = np.unique(table.point).size
    n_hold = np.unique(table.point[hold]).size
    cmd = command or (
        f"python -m bench.calibration.fit {sweep_dir} --out {out_model} --holdout {holdout:g} --seed {seed}"
        + (f" --soc-weight {soc_weight:g}" if soc_weight != SOC_WEIGHT else "")
    )
    header = [
        "Control-oriented CA50 model (Sui, Hall & Kapadia Eqs. 1, 3, 4, 13), calibrated on the emulator.",
        "Schema: see controller/models/paper.yaml. Generated file: do not edit, regenerate with",
        f"  {cmd}",
        _sweep_meta(sweep_dir, table) + ";",
        f"fit on {n_points - n_hold} points, {n_hold} held out (split seed {seed}).",
        "Eq. 3 fitted to the true T_IVC, Eq. 4 to the true P_IVC (per cylinder), Eq. 13 (shared) by",
        f"Levenberg-Marquardt to the measured CA50 and SOC (SOC residual weight {soc_weight:g}), "
        f"kc bounded to {KC_RANGE[0]:g}..{KC_RANGE[1]:g};",
        f"EGR from Eq. 1 (ambient O2 mass fraction {X_O2_AMB}), X_d = EGR + X_r with X_r = {M.X_R_MEAN}.",
        "Units: pressure bar, EGR fraction (why: see the docstring of bench/calibration/fit.py).",
    ]
    description = f"Calibrated on an emulator sweep ({n_points} points) by bench.calibration.fit"
    out_model.parent.mkdir(parents=True, exist_ok=True)
    out_model.write_text(_model_yaml(cyl, comb, header, description), encoding="utf-8")
    model = M.load_model(out_model)

    pred = predict(model, table)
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
    validation = {"cylinders": cylinders}
    (sweep_dir / "validation.json").write_text(json.dumps(validation, indent=2) + "\n", encoding="utf-8")

    def rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
        return round(float(np.sqrt(np.mean((a[mask] - b[mask]) ** 2))), 6) if mask.any() else math.nan

    metrics = {}
    for name, key, meas in (
        ("t_ivc_K", "t_ivc_K", table.t_ivc_K), ("p_ivc_bar", "p_ivc_bar", table.p_ivc_bar),
        ("soc_cad", "soc_cad", table.soc_cad), ("ca50_cad", "ca50_cad", table.ca50_cad),
    ):  # fmt: skip
        metrics[name] = {"train": rmse(pred[key], meas, ~hold), "holdout": rmse(pred[key], meas, hold)}
    _parity_png(sweep_dir / "parity_soc.png", "SOC: model (SOI + alpha x1) vs. sweep", "SOC",
                table, pred["soc_cad"], table.soc_cad, hold)  # fmt: skip
    _parity_png(sweep_dir / "parity_ca50.png", "CA50: model (Eq. 13) vs. sweep", "CA50",
                table, pred["ca50_cad"], table.ca50_cad, hold)  # fmt: skip
    return {
        "model": str(out_model),
        "validation": validation,
        "rmse": metrics,
        "points": {"train": int(n_points - n_hold), "holdout": int(n_hold)},
        "iterations": iterations,
        "x_r": M.X_R_MEAN,
        "units": {"pressure": UNITS.pressure, "egr": UNITS.egr},
        "unsettled_points": int(np.unique(table.point[table.unsettled]).size),
    }


# --------------------------------------------------------------------------------------------- CLI


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench.calibration.fit DIR --out MODEL.yaml [--holdout 0.2] [--seed 0]``.

    Returns
    -------
    int
        0 on success, 2 on a bad directory, table or argument (one-line message on stderr).
    """
    p = _Parser(prog="python -m bench.calibration.fit", description="Calibrate the CA50 model from a sweep.")
    p.add_argument("sweep_dir", help="directory with sweep.csv (from `hil sweep`)")
    p.add_argument("--out", required=True, help="model YAML to write")
    p.add_argument("--holdout", type=float, default=0.2, help="fraction of points held out (default 0.2)")
    p.add_argument("--seed", type=int, default=0, help="hold-out split seed (default 0)")
    p.add_argument(
        "--soc-weight",
        type=float,
        default=SOC_WEIGHT,
        help=f"weight of SOC residuals in the Eq. 13 fit ({SOC_WEIGHT:g})",
    )
    args = p.parse_args(argv)
    command = (
        f"python -m bench.calibration.fit {args.sweep_dir} --out {args.out} "
        f"--holdout {args.holdout:g} --seed {args.seed}"
        + (f" --soc-weight {args.soc_weight:g}" if args.soc_weight != SOC_WEIGHT else "")
    )
    try:
        result = calibrate(
            args.sweep_dir,
            args.out,
            holdout=args.holdout,
            seed=args.seed,
            soc_weight=args.soc_weight,
            command=command,
        )
    except (CalibrationError, M.ModelFileError) as exc:
        sys.stderr.write(f"calibrate: error: {exc}\n")
        return 2
    lines = [f"wrote {result['model']} ({result['points']['train']} training, "
             f"{result['points']['holdout']} held-out points)"]  # fmt: skip
    for name, m in result["rmse"].items():
        lines.append(f"  RMSE {name:10s} train {m['train']:.4g}  held out {m['holdout']:.4g}")
    lines.append("  held out, CAD: cyl  SOC std  SOC max  CA50 std  CA50 max")
    for row in result["validation"]["cylinders"]:
        lines.append(
            f"                 {row['cylinder']:3d}  {row['soc_std']:7.3f}  {row['soc_max']:7.3f}  "
            f"{row['ca50_std']:8.3f}  {row['ca50_max']:8.3f}"
        )
    if result["unsettled_points"]:
        lines.append(
            f"  warning: {result['unsettled_points']} points were not at steady state "
            f"(drift over the averaging window above {DRIFT_LIMITS}); consider a longer sweep --duration"
        )
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
