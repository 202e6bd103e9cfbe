"""Score v2: the metrics of one cylinder's CA50 error over one phase, and their per-phase summary.

Pure functions of the error series ``e = CA50 - ref`` (CAD) of one cylinder's *clocked* fired cycles
in one phase, in order (the clock starts at activation in phase 0 and at the cylinder's first event
of a later phase, see :mod:`bench.score`), and of those cycles' times (s). Nothing here reads a log.

Definitions (all per cylinder and phase)
    settle cycles at a band ``b`` (``settle_index``)
        number of fired cycles from the clock start until ``|e| <= b`` holds for every remaining
        cycle of the phase ("enter and stay"): 0 if it holds from the start, ``None`` if the last
        cycle of the phase is outside the band (never settles). Bands: the paper's 1 CAD
        (``settle_cycles``, the paper's settle) and the tighter :data:`TIGHT_BANDS_CAD` 0.5 and
        0.1 CAD (``settle_cycles_0p5``, ``settle_cycles_0p1``).
    iae
        integral of ``|e|`` over the phase's clocked cycles, one cycle as the unit of time:
        ``sum |e_k|`` (CAD x cycles). A phase at 1500 rpm has 25 % more cycles in the same time
        than one at 1200 rpm, so a steady error of the same size adds 25 % more.
    peak_err
        ``max |e|`` over the phase's clocked cycles (CAD): the largest error after the change
        (after activation in phase 0, start-up transient included).
    overshoot
        ``max |e|`` from the first cycle inside the paper's 1 CAD band on (inclusive); 0.0 when it
        never enters the band (the paper's "overshoot", unchanged from score v1).
    steady state (``ss_err_min``, ``ss_err_max``, ``err_mean``, ``err_std``)
        min, max, mean and population standard deviation (ddof 0) of ``e`` over the clocked cycles
        in the phase's last :data:`SS_WINDOW_S` seconds (``t >= t_end - 2 s``, ``t_end`` the phase's
        last COMBUSTION event of any cylinder): a time window, so it holds 21 cycles of a cylinder
        at 1200 rpm (0.1 s per cycle) and 26 at 1500 rpm (0.08 s). ``None`` when it holds none.

Summary per phase (:func:`summarise`, over the cylinders' rows): the max settle cycles per band
(``None`` if any cylinder never settles), the min..max of the steady-state band, of the overshoot and
of the steady-state mean, and the max of ``iae``, ``peak_err`` and ``err_std`` (the worst cylinder).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The paper's settling band half-width (CAD): "errors less than +-1 CAD after 10 cycles".
PAPER_BAND_CAD = 1.0
#: The tighter bands of score v2 (CAD), each with its own settle column.
TIGHT_BANDS_CAD: tuple[float, ...] = (0.5, 0.1)
#: Length of the steady-state window at the end of each phase (s).
SS_WINDOW_S = 2.0
#: Tolerance when comparing |error| with a band (CA50 is quantised to 0.01 CAD on the wire, so an
#: error of exactly 0.1 CAD may come out of the subtraction as 0.1000000000000005).
BAND_EPS = 1e-9

__all__ = [
    "BAND_EPS", "PAPER_BAND_CAD", "SS_WINDOW_S", "SteadyState", "TIGHT_BANDS_CAD", "iae", "overshoot_of",
    "peak_abs_error", "phase_metrics", "settle_index", "settle_key", "steady_state", "summarise",
]  # fmt: skip


def settle_key(band_cad: float) -> str:
    """The metrics key of a tight band's settle cycles: ``settle_cycles_0p5`` for 0.5 CAD.

    The paper's band is always ``settle_cycles`` (see :func:`phase_metrics`).
    """
    return "settle_cycles_" + f"{band_cad:g}".replace(".", "p")


def settle_index(err: np.ndarray, band: float = PAPER_BAND_CAD) -> int | None:
    """Cycles until ``|err| <= band`` holds to the end: 0 if always, ``None`` if the last one is out.

    :param err: CA50 errors (CAD) of consecutive fired cycles from the clock start.
    :param band: band half-width (CAD).
    """
    err = np.asarray(err, dtype=float)
    bad = np.flatnonzero(np.abs(err) > band + BAND_EPS)
    if bad.size == 0:
        return 0
    if bad[-1] == err.size - 1:
        return None
    return int(bad[-1]) + 1


def overshoot_of(err: np.ndarray, band: float = PAPER_BAND_CAD) -> float:
    """Max ``|err|`` (CAD) from the first cycle inside the band on; 0.0 if it never enters the band."""
    err = np.asarray(err, dtype=float)
    inside = np.flatnonzero(np.abs(err) <= band + BAND_EPS)
    if inside.size == 0:
        return 0.0
    return float(np.max(np.abs(err[inside[0] :])))


def iae(err: np.ndarray) -> float:
    """Integral of ``|err|`` over the cycles (CAD x cycles): ``sum |e_k|``; 0.0 for no cycle."""
    return float(np.sum(np.abs(np.asarray(err, dtype=float))))


def peak_abs_error(err: np.ndarray) -> float | None:
    """``max |err|`` (CAD) over the cycles, ``None`` for no cycle."""
    err = np.asarray(err, dtype=float)
    return float(np.max(np.abs(err))) if err.size else None


@dataclass(frozen=True)
class SteadyState:
    """Error statistics over the steady-state window (CAD; ``std`` is the population std, ddof 0)."""

    min: float
    max: float
    mean: float
    std: float
    cycles: int  #: cycles in the window


def steady_state(
    err: np.ndarray, time_s: np.ndarray, t_end_s: float, window_s: float = SS_WINDOW_S
) -> SteadyState | None:
    """Statistics of ``err`` over the cycles with ``time_s >= t_end_s - window_s``; ``None`` if none.

    :param time_s: time (s) of each cycle of ``err``.
    :param t_end_s: end of the phase (s): its last COMBUSTION event of any cylinder.
    """
    err, time_s = np.asarray(err, dtype=float), np.asarray(time_s, dtype=float)
    window = err[time_s >= t_end_s - window_s - BAND_EPS]
    if window.size == 0:
        return None
    return SteadyState(
        float(window.min()), float(window.max()), float(window.mean()), float(window.std()), int(window.size)
    )


def _finite(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def phase_metrics(
    err: np.ndarray,
    time_s: np.ndarray,
    t_end_s: float,
    *,
    band_cad: float = PAPER_BAND_CAD,
    window_s: float = SS_WINDOW_S,
) -> dict[str, Any]:
    """Every score-v2 metric of one cylinder in one phase (see the module docstring).

    :param err: errors (CAD) of the clocked fired cycles of the phase, in order.
    :param time_s: their times (s).
    :param band_cad: the paper's band (CAD), scored as ``settle_cycles`` and used by ``overshoot``.
    :returns: ``settle_cycles``, one ``settle_cycles_<band>`` per tight band, ``ss_err_min``,
        ``ss_err_max``, ``overshoot``, ``err_mean``, ``err_std``, ``iae``, ``peak_err``.
    """
    err = np.asarray(err, dtype=float)
    ss = steady_state(err, time_s, t_end_s, window_s)
    row: dict[str, Any] = {"settle_cycles": settle_index(err, band_cad) if err.size else None}
    for band in TIGHT_BANDS_CAD:
        row[settle_key(band)] = settle_index(err, band) if err.size else None
    row.update(
        ss_err_min=_finite(ss.min) if ss else None,
        ss_err_max=_finite(ss.max) if ss else None,
        overshoot=overshoot_of(err, band_cad) if err.size else 0.0,
        err_mean=_finite(ss.mean) if ss else None,
        err_std=_finite(ss.std) if ss else None,
        iae=_finite(iae(err)) if err.size else None,
        peak_err=_finite(peak_abs_error(err)),
    )
    return row


def _max_cycles(rows: list[dict[str, Any]], key: str) -> int | None:
    values = [r.get(key) for r in rows]
    return None if (not values or None in values) else int(max(values))


def _extreme(rows: list[dict[str, Any]], key: str, pick: Any) -> float | None:
    values = [r[key] for r in rows if r.get(key) is not None]
    return float(pick(values)) if values else None


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The per-phase summary of the cylinders' :func:`phase_metrics` rows (see the module docstring)."""
    out: dict[str, Any] = {"settle_cycles_max": _max_cycles(rows, "settle_cycles")}
    for band in TIGHT_BANDS_CAD:
        out[settle_key(band) + "_max"] = _max_cycles(rows, settle_key(band))
    for key in ("ss_err", "overshoot", "err_mean"):
        lo, hi = (f"{key}_min", f"{key}_max") if key == "ss_err" else (key, key)
        out[f"{key}_min"] = _extreme(rows, lo, min)
        out[f"{key}_max"] = _extreme(rows, hi, max)
    for key in ("iae", "peak_err", "err_std"):
        out[f"{key}_max"] = _extreme(rows, key, max)
    return out
