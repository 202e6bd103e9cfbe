"""Score a recorded HIL run (any python-can log) the way the paper evaluates its controllers.

Loading (:func:`load_run`)
    Every frame is read and decoded by :mod:`bench.buslog` (any python-can log format, the shared
    codec, one :class:`dbc.E2EReceiver` per log; the counting rules are in its docstring). The time
    axis is ``msg.timestamp`` minus the first frame's timestamp (seconds; simulated time for emulator
    logs, wall time for a real engine). The engine cycle counter (``Cycle``, modulo 65536) is
    unwrapped per cylinder (:class:`bench.buslog.CycleUnwrapper`). SIM_TRUTH carries physical truth
    only; the true states x1, x2 are formed here, in the coordinates of the controller's model
    (:class:`TruthSeries`).

Reference and phases
    The reference in force for a combustion event is the ``CA50Ref`` of the latest accepted
    BENCH_CMD before it in log order, and its phase is that frame's ``Phase``. Events before the
    first BENCH_CMD (or in a log without any) use ``ref_default`` (8.0 CAD aTDC) and phase 0.
    A phase therefore starts at the first COMBUSTION after the Phase value changes. All events
    carrying the same Phase value form one phase; phases are reported in order of appearance.

Definitions (per cylinder and phase; errors ``e = CA50 - ref`` in CAD; unfired events, i.e.
``CA50Valid = 0``, are ignored everywhere)
    activation
        the cylinder's first fired COMBUSTION whose ``SoiSource`` is Commanded (0). Events before
        it are not "controlled" and never scored. The settling clock of phase 0 starts there (the
        paper's cycle 3); for a later phase it starts at the cylinder's first event of the phase
        (or at activation, if that comes later).
    the metrics of the clocked cycles
        settle cycles at the paper's +-1 CAD (``settle_cycles``) and at +-0.5 and +-0.1 CAD
        (``settle_cycles_0p5``, ``settle_cycles_0p1``; ``None``/null = never settles), the
        integral of |e| (``iae``, CAD x cycles), the peak |e| (``peak_err``), the overshoot and the
        steady state over the phase's last 2.0 s (``ss_err_min``, ``ss_err_max``, ``err_mean``,
        ``err_std``), the phase ending at its last COMBUSTION event (any cylinder, by ``time_s``):
        defined in :mod:`bench.metrics`.
    summary
        per phase: :func:`bench.metrics.summarise` over the cylinders (max settle per band, ``None``
        if any cylinder never settles; min/max of the ss band, overshoot and ss mean; max of iae,
        peak and ss std), start/end time and the last reference; the frame counts; and
        ``whole_run_err_std`` per cylinder: the population std of ``e`` over all fired controlled
        cycles of the whole run (the paper's Table 12 metric).

:func:`write_metrics` writes the document as ``metrics.json`` (indent 2, floats rounded to 4
decimals, NaN/inf written as null).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller.model import ControlModel, alpha, beta, load_model
from dbc import Codec

from .buslog import CycleUnwrapper, FrameCounts, decode_frames, read_log
from .metrics import PAPER_BAND_CAD, SS_WINDOW_S, TIGHT_BANDS_CAD, phase_metrics, summarise

#: Default CA50 reference (CAD aTDC) when a log carries no BENCH_CMD.
REF_DEFAULT_CAD = 8.0
#: Settling band half-width (CAD): the paper's 1 CAD.
BAND_CAD = PAPER_BAND_CAD
SOI_COMMANDED = 0


def _arr(values: list[float], dtype: type = float) -> np.ndarray:
    return np.asarray(values, dtype=dtype)


@dataclass
class CylinderSeries:
    """All COMBUSTION events of one cylinder, in log order (unfired events included, ``fired`` False).

    ``time_s`` (s from the first frame), ``cycle`` (unwrapped engine cycle), ``ca50`` (CAD aTDC,
    NaN when unfired), ``ca50_ref`` (CAD aTDC, reference in force), ``soi`` (applied SOI, CAD aTDC),
    ``phase`` (BENCH_CMD Phase in force), ``soi_source`` (0 Commanded .. 4 BaseMapStartup).
    """

    time_s: np.ndarray
    cycle: np.ndarray
    ca50: np.ndarray
    fired: np.ndarray
    ca50_ref: np.ndarray
    soi: np.ndarray
    phase: np.ndarray
    soi_source: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """CA50 - reference (CAD), NaN for unfired events."""
        return self.ca50 - self.ca50_ref

    def activation_index(self) -> int | None:
        """Index of the first fired event with SoiSource Commanded, or ``None``."""
        hits = np.flatnonzero(self.fired & (self.soi_source == SOI_COMMANDED))
        return int(hits[0]) if hits.size else None

    def controlled(self) -> np.ndarray:
        """Mask of fired events at or after activation."""
        act = self.activation_index()
        mask = np.zeros(self.time_s.shape, dtype=bool)
        if act is not None:
            mask[act:] = True
        return mask & self.fired


@dataclass
class StateSeries:
    """CTRL_STATUS of one cylinder: ``time_s`` (s), ``mode``, ``x1hat``, ``x2hat``, ``faults``."""

    time_s: np.ndarray
    mode: np.ndarray
    x1hat: np.ndarray
    x2hat: np.ndarray
    faults: np.ndarray


@dataclass
class TruthSeries:
    """SIM_TRUTH page 1 of one cylinder's fired events and the true states they give.

    ``time_s`` (s), ``cycle`` and ``soi`` (unwrapped cycle and applied SOI, CAD aTDC, of the preceding
    COMBUSTION of the cylinder: -1 and NaN if none), the plant's true ``soc``, ``ca50`` (CAD aTDC, before
    the analyser's noise), ``phi`` (of the cylinder's charge) and ``speed_rpm``; and the true states in
    the controller model's own coordinates (Eqs. 14, 17, 18 with the model's c12, c17)::

        x1 = (SOC - SOI) / alpha(N, phi),   x2 = (CA50 - SOC) / beta(phi)

    so that ``CA50 = SOI + alpha x1 + beta x2`` holds exactly, as the observed CTRL_STATUS states
    X1Hat, X2Hat are defined (NaN where SOI is unknown or phi is not positive).
    """

    time_s: np.ndarray
    cycle: np.ndarray
    soi: np.ndarray
    soc: np.ndarray
    ca50: np.ndarray
    phi: np.ndarray
    speed_rpm: np.ndarray
    x1: np.ndarray
    x2: np.ndarray


def true_states(
    model: ControlModel, soi: float, soc: float, ca50: float, phi: float, speed_rpm: float
) -> tuple[float, float]:
    """(x1, x2) of one event in ``model``'s coordinates (see :class:`TruthSeries`); NaN if undefined."""
    if not (phi > 0.0 and speed_rpm > 0.0 and math.isfinite(soi)):
        return math.nan, math.nan
    return (soc - soi) / alpha(speed_rpm, phi, model), (ca50 - soc) / beta(phi, model)


@dataclass
class CommandSeries:
    """SOI_CMD of one cylinder: ``time_s`` (s), ``cycle`` (unwrapped), ``soi`` (CAD aTDC), ``mode``."""

    time_s: np.ndarray
    cycle: np.ndarray
    soi: np.ndarray
    mode: np.ndarray


@dataclass
class RunData:
    """A loaded run: per-cylinder series plus air-path, controller and truth series (time in s)."""

    cylinders: dict[int, CylinderSeries]
    pim_time_s: np.ndarray
    pim_kpa: np.ndarray
    speed_time_s: np.ndarray
    speed_rpm: np.ndarray
    bench_time_s: np.ndarray
    bench_phase: np.ndarray
    bench_ref: np.ndarray
    states: dict[int, StateSeries]
    truth: dict[int, TruthSeries]
    commands: dict[int, CommandSeries]
    counts: FrameCounts
    ref_default: float = REF_DEFAULT_CAD
    source: str = ""
    truth_model: str = ""  #: the model file whose coordinates the true states are in

    @property
    def pim_bar(self) -> np.ndarray:
        """Intake manifold absolute pressure (bar)."""
        return self.pim_kpa / 100.0

    def phases(self) -> list[int]:
        """Phase values of the combustion events, in order of first appearance."""
        first: dict[int, float] = {}
        for series in self.cylinders.values():
            for phase in np.unique(series.phase):
                t0 = float(series.time_s[series.phase == phase].min())
                first[int(phase)] = min(first.get(int(phase), math.inf), t0)
        return sorted(first, key=lambda p: (first[p], p))


#: TruthSeries columns in field order (t, cycle, then the floats).
_TRUTH_COLUMNS = ("t", "cy", "soi", "soc", "ca", "phi", "n", "x1", "x2")


def load_run(
    path: str | Path,
    *,
    ref_default: float = REF_DEFAULT_CAD,
    codec: Codec | None = None,
    model: ControlModel | None = None,
) -> RunData:
    """Read a python-can log (.blf .asc .log .csv .trc ...) into tidy per-cylinder arrays.

    :param path: log file.
    :param ref_default: CA50 reference (CAD aTDC) used before/without any BENCH_CMD.
    :param codec: decoder (the shipped DBC's when ``None``).
    :param model: the controller model whose coordinates the true states x1, x2 are formed in (the
        run's own; ``None``: the controller's default, :func:`controller.model.load_model`).
    """
    codec = codec or Codec.default()
    model = model or load_model(None)
    counts = FrameCounts()
    ref, phase = float(ref_default), 0
    comb: dict[int, dict[str, list[float]]] = {}
    last_cycle: dict[int, int] = {}
    last_soi: dict[int, float] = {}
    cols: dict[str, list[float]] = {k: [] for k in ("pim_t", "pim", "spd_t", "spd", "b_t", "b_ph", "b_ref")}
    states: dict[int, dict[str, list[float]]] = {}
    truth: dict[int, dict[str, list[float]]] = {}
    cmds: dict[int, dict[str, list[float]]] = {}
    no_truth_ca50 = codec.maximum("SIM_TRUTH", "CA50")
    unwrap_comb = CycleUnwrapper(codec.modulo("COMBUSTION", "Cycle"))
    unwrap_cmd = CycleUnwrapper(codec.modulo("SOI_CMD", "Cycle"))

    for decoded in decode_frames(read_log(path), codec, counts=counts):
        name = decoded.name
        t = float(decoded.timestamp) - (counts.first_timestamp or 0.0)
        sig = decoded.signals
        if name == "BENCH_CMD":
            ref, phase = float(sig["CA50Ref"]), int(sig["Phase"])
            cols["b_t"].append(t)
            cols["b_ph"].append(phase)
            cols["b_ref"].append(ref)
        elif name == "COMBUSTION":
            cyl = int(sig["Cylinder"])
            cycle = unwrap_comb(cyl, int(sig["Cycle"]))
            last_cycle[cyl] = cycle
            last_soi[cyl] = float(sig["SOI"])
            fired = int(sig["CA50Valid"]) == 1
            row = comb.setdefault(cyl, {k: [] for k in ("t", "cy", "ca", "f", "r", "soi", "ph", "src")})
            row["t"].append(t)
            row["cy"].append(cycle)
            row["ca"].append(float(sig["CA50"]) if fired else math.nan)
            row["f"].append(fired)
            row["r"].append(ref)
            row["soi"].append(float(sig["SOI"]))
            row["ph"].append(phase)
            row["src"].append(int(sig["SoiSource"]))
        elif name == "AIRPATH":
            cols["pim_t"].append(t)
            cols["pim"].append(float(sig["IntakeManifoldPressure"]))
        elif name == "EEC1":
            cols["spd_t"].append(t)
            cols["spd"].append(float(sig["EngineSpeed"]))
        elif name == "CTRL_STATUS":
            row = states.setdefault(int(sig["Cylinder"]), {k: [] for k in ("t", "m", "x1", "x2", "fa")})
            row["t"].append(t)
            row["m"].append(int(sig["Mode"]))
            row["x1"].append(float(sig["X1Hat"]))
            row["x2"].append(float(sig["X2Hat"]))
            row["fa"].append(int(sig["Faults"]))
        elif name == "SIM_TRUTH" and int(sig["Page"]) == 1 and float(sig["CA50"]) < no_truth_ca50:
            cyl = int(sig["Cylinder"])  # (an unfired event carries the no-value CA50: no states)
            row = truth.setdefault(cyl, {k: [] for k in _TRUTH_COLUMNS})
            soi, soc, ca50 = last_soi.get(cyl, math.nan), float(sig["SOC"]), float(sig["CA50"])
            phi, speed = float(sig["EquivalenceRatio"]), float(sig["EngineSpeed"])
            x1, x2 = true_states(model, soi, soc, ca50, phi, speed)
            values = (t, last_cycle.get(cyl, -1), soi, soc, ca50, phi, speed, x1, x2)
            for key, value in zip(_TRUTH_COLUMNS, values, strict=True):
                row[key].append(value)
        elif name == "SOI_CMD":
            cyl = int(sig["Cylinder"])
            row = cmds.setdefault(cyl, {k: [] for k in ("t", "cy", "soi", "m")})
            row["t"].append(t)
            row["cy"].append(unwrap_cmd(cyl, int(sig["Cycle"])))
            row["soi"].append(float(sig["SOI"]))
            row["m"].append(int(sig["Mode"]))

    cylinders = {
        cyl: CylinderSeries(
            time_s=_arr(r["t"]),
            cycle=_arr(r["cy"], np.int64),
            ca50=_arr(r["ca"]),
            fired=_arr(r["f"], bool),
            ca50_ref=_arr(r["r"]),
            soi=_arr(r["soi"]),
            phase=_arr(r["ph"], np.int64),
            soi_source=_arr(r["src"], np.int64),
        )
        for cyl, r in sorted(comb.items())
    }
    return RunData(
        cylinders=cylinders,
        pim_time_s=_arr(cols["pim_t"]),
        pim_kpa=_arr(cols["pim"]),
        speed_time_s=_arr(cols["spd_t"]),
        speed_rpm=_arr(cols["spd"]),
        bench_time_s=_arr(cols["b_t"]),
        bench_phase=_arr(cols["b_ph"], np.int64),
        bench_ref=_arr(cols["b_ref"]),
        states={
            c: StateSeries(
                _arr(r["t"]), _arr(r["m"], np.int64), _arr(r["x1"]), _arr(r["x2"]), _arr(r["fa"], np.int64)
            )
            for c, r in sorted(states.items())
        },
        truth={
            c: TruthSeries(_arr(r["t"]), _arr(r["cy"], np.int64), *(_arr(r[k]) for k in _TRUTH_COLUMNS[2:]))
            for c, r in sorted(truth.items())
        },
        commands={
            c: CommandSeries(_arr(r["t"]), _arr(r["cy"], np.int64), _arr(r["soi"]), _arr(r["m"], np.int64))
            for c, r in sorted(cmds.items())
        },
        counts=counts,
        ref_default=float(ref_default),
        source=str(path),
        truth_model=model.source,
    )


def _opt(value: float) -> float | None:
    """A float, or ``None`` for NaN/inf."""
    return float(value) if math.isfinite(value) else None


def _score_cylinder(
    series: CylinderSeries, phase: int, t_end: float, band: float, window_s: float
) -> dict[str, Any] | None:
    in_phase = series.phase == phase
    if not in_phase.any():
        return None
    clocked = in_phase & series.controlled()
    err, times = series.error[clocked], series.time_s[clocked]
    metrics = phase_metrics(err, times, t_end, band_cad=band, window_s=window_s)
    return {"phase": int(phase), "cylinder": 0, **metrics}


def _phase_summary(phase: int, rows: list[dict[str, Any]], run: RunData) -> dict[str, Any]:
    times = [s.time_s[s.phase == phase] for s in run.cylinders.values()]
    times = [t for t in times if t.size]
    refs = [
        (s.time_s[s.phase == phase][-1], s.ca50_ref[s.phase == phase][-1])
        for s in run.cylinders.values()
        if (s.phase == phase).any()
    ]
    return {
        "phase": int(phase),
        **summarise(rows),
        "start_s": float(min(t[0] for t in times)),
        "end_s": float(max(t[-1] for t in times)),
        "ca50_ref": float(max(refs)[1]),
    }


def whole_run_err_std(run: RunData) -> dict[str, float | None]:
    """Population std (CAD) of CA50 - ref over all fired controlled cycles, per cylinder ("1".."6")."""
    out: dict[str, float | None] = {}
    for cyl, series in run.cylinders.items():
        err = series.error[series.controlled()]
        out[str(cyl)] = _opt(float(err.std())) if err.size else None
    return out


def score(
    run: RunData,
    scenario: str,
    law: str,
    *,
    band_cad: float = BAND_CAD,
    ss_window_s: float = SS_WINDOW_S,
) -> dict[str, Any]:
    """The metrics document of a run (see the module docstring for every definition).

    :param scenario: scenario name (e.g. ``"case1"``), copied into the document.
    :param law: control law (one of :class:`controller.modes.LawName`), copied into the document.
    :param band_cad: settling band half-width (CAD).
    :param ss_window_s: steady-state window at the end of each phase (s).
    """
    rows: list[dict[str, Any]] = []
    phases_summary: list[dict[str, Any]] = []
    for phase in run.phases():
        t_end = max(
            float(s.time_s[s.phase == phase].max())
            for s in run.cylinders.values()
            if (s.phase == phase).any()
        )
        phase_rows = []
        for cyl, series in run.cylinders.items():
            row = _score_cylinder(series, phase, t_end, band_cad, ss_window_s)
            if row is not None:
                row["cylinder"] = int(cyl)
                phase_rows.append(row)
        rows.extend(phase_rows)
        phases_summary.append(_phase_summary(phase, phase_rows, run))
    return {
        "scenario": str(scenario),
        "law": str(law),
        "rows": rows,
        "summary": {
            "phases": phases_summary,
            "whole_run_err_std": whole_run_err_std(run),
            "frames": run.counts.as_dict(),
            "ref_default": run.ref_default,
            "band_cad": float(band_cad),
            "tight_bands_cad": [float(b) for b in TIGHT_BANDS_CAD],
            "ss_window_s": float(ss_window_s),
        },
    }


def clean_json(value: Any, digits: int = 4) -> Any:
    """Round floats to ``digits`` decimals and replace NaN/inf by ``None``, recursively."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return round(f, digits) if math.isfinite(f) else None
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, dict):
        return {str(k): clean_json(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_json(v, digits) for v in value]
    return value


def write_metrics(doc: dict[str, Any], out_dir: str | Path) -> Path:
    """Write ``out_dir/metrics.json`` (indent 2, floats to 4 decimals, no NaN) and return its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "metrics.json"
    path.write_text(json.dumps(clean_json(doc), indent=2, allow_nan=False) + "\n")
    return path
