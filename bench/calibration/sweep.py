"""Steady-state calibration sweep: the emulator node at fixed SOI over the paper's Table 2 ranges.

Each operating point of a seeded, space-filling design (:mod:`bench.calibration.design`) runs the real
engine node (:class:`emulator.node.EngineNode`) in lockstep with the ECU's calibration-tool SOI override
(every cylinder injects at the point's SOI from cycle 2 on; no controller). The node's frames are
received in memory by the other end of an in-process bus (:class:`bench.inprocess.MemoryBus`) exactly
as a bus logger would see them, decoded by the bench's log decoder
(:mod:`bench.buslog`, the shared codec, E2E checked), and the last ``window_s`` seconds of simulated
time are averaged per cylinder. Nothing is read from the plant directly: :func:`rows_from_frames`
gives the same columns from a real engine's log (``bench.buslog.read_log``).

Output
------
``DIR/sweep.csv`` -- one :class:`~bench.calibration.table.SweepRow` per operating point and cylinder,
sorted by point then cylinder (columns, units and format: :mod:`bench.calibration.table`).

Intermediate files: ``DIR/sweep.json`` (the sweep's parameters, checked on ``--resume``),
``DIR/points/NNN.json`` (one finished point, written atomically; ``--resume`` skips these) and, with
``--keep-logs``, ``DIR/logs/point_NNN.blf`` (every frame of the point, simulated-time stamps).

Determinism: the design depends only on ``(points, seed)``, each point's plant seed only on
``(seed, point)``, and the lockstep node only on its seed, so the same arguments give the same CSV
bytes whatever the number of workers.

The command line (``hil sweep``, ``python -m bench.calibration.sweep``) is in :mod:`bench.calibration.cli`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TypeVar

import can
import numpy as np

import engines
from bench.buslog import decode_frames
from common.config import Bounds, Rule, convert
from dbc import Codec
from transport import open_log

from .design import DESIGN_KEYS, RANGES, design
from .table import SweepRow, write_atomic, write_table

__all__ = [
    "DURATION_S",
    "RANGES",
    "WINDOW_S",
    "SweepError",
    "SweepRunError",
    "main",
    "point_seed",
    "rows_from_frames",
    "run_point",
    "run_sweep",
]

#: Default simulated time per point (s) and the averaging window at its end (s). Checked with
#: ``benchmarks/bench_sweep.py --check-settling`` (Table 2 corners, window means vs. a 30-s run): with the
#: plant at the time of writing the worst differences are 0.008 CAD CA50, 0.08 K T_IVC, 0.3 kPa P_im at 12 s,
#: against 0.07 CAD, 0.5 K, 6.7 kPa at 8 s (high-EGR points still settle at 8 s). Re-check after plant
#: changes; the ``*_drift_*`` columns flag unsettled points in every sweep.
DURATION_S = 12.0
WINDOW_S = 2.0
N_CYL = 6
_FORMAT_VERSION = 1


class SweepError(ValueError):
    """Bad sweep arguments or an inconsistent output directory; the text is one line for the user."""


class SweepRunError(RuntimeError):
    """An operating point failed to run (plant, engine file or node error); names the point."""


# --------------------------------------------------------------------------------------------- one point


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else math.nan


def _drift(samples: list[tuple[float, float]]) -> float:
    """Mean of the second half (in time) minus mean of the first half of ``(t, value)`` samples."""
    if len(samples) < 2:
        return math.nan
    t_mid = (samples[0][0] + samples[-1][0]) / 2.0
    late = [v for t, v in samples if t > t_mid]
    early = [v for t, v in samples if t <= t_mid]
    return _mean(late) - _mean(early) if late and early else math.nan


def _std(values: list[float]) -> float:
    return float(np.std(values)) if len(values) > 1 else (0.0 if values else math.nan)


def rows_from_frames(
    frames: Iterable[can.Message], t_from_s: float, codec: Codec | None = None
) -> dict[int, dict[str, float]]:
    """Average decoded frames with timestamp >= ``t_from_s`` into one result per cylinder.

    Frames are decoded by :func:`bench.buslog.decode_frames` (E2E-rejected frames are left out).

    Parameters
    ----------
    frames : iterable of can.Message
        Frames as logged on the bus (timestamps in s), e.g. :func:`bench.buslog.read_log`.
    t_from_s : float
        Start of the averaging window, s (same clock as the timestamps).
    codec : Codec, optional
        Codec to decode with (default :meth:`Codec.default`).

    Returns
    -------
    dict
        Cylinder (1..6) -> the measured, analyser and truth columns of a
        :class:`~bench.calibration.table.SweepRow` (units there).
    """
    codec = codec or Codec.default()
    air: dict[str, list[float]] = {k: [] for k in ("p_im_kpa", "t_im_K", "x_o2_im", "x_o2_em", "phi")}
    speed: list[float] = []
    p_im_t: list[tuple[float, float]] = []
    ca50_t: dict[int, list[tuple[float, float]]] = {c: [] for c in range(1, N_CYL + 1)}
    cyl: dict[int, dict[str, list[float]]] = {
        c: {k: [] for k in ("soi", "ca50", "soc", "bd", "egr", "xr", "pivc", "tivc", "phit", "soct", "ca50t")}
        for c in range(1, N_CYL + 1)
    }
    airpath = {
        "IntakeManifoldPressure": "p_im_kpa", "IntakeManifoldTemp": "t_im_K",
        "IntakeO2Fraction": "x_o2_im", "ExhaustO2Fraction": "x_o2_em", "EquivalenceRatio": "phi",
    }  # fmt: skip
    wanted = {"EEC1", "AIRPATH", "COMBUSTION", "COMBUSTION_DETAIL", "SIM_TRUTH"}
    # DETAIL and SIM_TRUTH follow their COMBUSTION frame at the same event; keep only fired events.
    valid_cycles: dict[int, set[int]] = {c: set() for c in range(1, N_CYL + 1)}
    last_valid = {c: False for c in range(1, N_CYL + 1)}
    window = (msg for msg in frames if msg.timestamp >= t_from_s)
    for d in decode_frames(window, codec, names=wanted):
        s = d.signals
        if d.name == "EEC1":
            speed.append(float(s["EngineSpeed"]))
        elif d.name == "AIRPATH":
            for sig, key in airpath.items():
                air[key].append(float(s[sig]))
            p_im_t.append((float(d.timestamp), float(s["IntakeManifoldPressure"])))
        elif d.name == "COMBUSTION":
            c = int(s["Cylinder"])
            last_valid[c] = int(s["CA50Valid"]) == 1
            if last_valid[c]:
                cyl[c]["soi"].append(float(s["SOI"]))
                cyl[c]["ca50"].append(float(s["CA50"]))
                ca50_t[c].append((float(d.timestamp), float(s["CA50"])))
                valid_cycles[c].add(int(s["Cycle"]) % codec.modulo("COMBUSTION_DETAIL", "CycleLow"))
        elif d.name == "COMBUSTION_DETAIL":
            c = int(s["Cylinder"])
            if int(s["CycleLow"]) in valid_cycles[c]:
                cyl[c]["soc"].append(float(s["SOC"]))
                cyl[c]["bd"].append(float(s["BurnDuration"]))
        elif d.name == "SIM_TRUTH":
            c = int(s["Cylinder"])
            if not last_valid[c]:
                continue
            if int(s["Page"]) == 0:
                for sig, key in (
                    ("EGR", "egr"),
                    ("ResidualFraction", "xr"),
                    ("PIVC", "pivc"),
                    ("TIVC", "tivc"),
                ):
                    cyl[c][key].append(float(s[sig]))
            else:
                for sig, key in (("EquivalenceRatio", "phit"), ("SOC", "soct"), ("CA50", "ca50t")):
                    cyl[c][key].append(float(s[sig]))
    common = {
        "speed_rpm": _mean(speed),
        **{k: _mean(v) for k, v in air.items()},
        "p_im_drift_kpa": _drift(p_im_t),
    }
    out: dict[int, dict[str, float]] = {}
    for c, v in cyl.items():
        out[c] = {
            **common,
            "soi_cad": _mean(v["soi"]),
            "ca50_cad": _mean(v["ca50"]),
            "ca50_std_cad": _std(v["ca50"]),
            "ca50_drift_cad": _drift(ca50_t[c]),
            "soc_cad": _mean(v["soc"]),
            "burn_duration_cad": _mean(v["bd"]),
            "n_events": len(v["ca50"]),
            "egr_true": _mean(v["egr"]),
            "x_r_true": _mean(v["xr"]),
            "p_ivc_bar_true": _mean(v["pivc"]),
            "t_ivc_K_true": _mean(v["tivc"]),
            "phi_true": _mean(v["phit"]),
            "soc_true_cad": _mean(v["soct"]),
            "ca50_true_cad": _mean(v["ca50t"]),
        }
    return out


def point_seed(seed: int, index: int) -> int:
    """Plant seed of design point ``index`` of a sweep with seed ``seed`` (non-negative int)."""
    return seed * 100_003 + index


def run_point(
    index: int,
    point: dict[str, float],
    *,
    seed: int = 0,
    duration_s: float = DURATION_S,
    window_s: float = WINDOW_S,
    log_path: Path | None = None,
    engine: str | None = None,
) -> list[SweepRow]:
    """Run one operating point on the emulator node in lockstep and average its last frames.

    Parameters
    ----------
    index : int
        Design index (names the point; sets the plant seed with ``seed``).
    point : dict
        One entry of :func:`design` (rpm, K, bar absolute, -, fraction, CAD aTDC).
    seed : int
        Sweep seed.
    duration_s : float
        Simulated time of the point, s.
    window_s : float
        Averaging window at the end of the run, s.
    log_path : Path, optional
        Write every frame to this log file (:func:`transport.open_log`: any python-can format, e.g.
        ``.blf``; simulated time from the wall-clock time the point started).
    engine : str, optional
        A shipped engine's name or an engine file (default: the default engine).

    Returns
    -------
    list of dict
        Six rows (cylinders 1..6).
    """
    from bench.inprocess import memory_bus_pair
    from emulator.config import load_engine_file
    from emulator.node import EngineNode, SimMode
    from emulator.plant import Engine
    from emulator.scenario import parse_scenario

    scenario = parse_scenario(
        {
            "name": f"sweep-point-{index:03d}",
            "duration_s": duration_s,
            "setpoints": [
                {"t": 0, **{k: point[k] for k in DESIGN_KEYS if k != "soi_cad"}, "ca50_ref": 8.0},
            ],
        },
        source=f"sweep point {index}",
    )
    plant_cfg, ecu = load_engine_file(engine)
    ecu = dataclasses.replace(ecu, soi_override_cad=point["soi_cad"])
    engine = Engine(plant_cfg, seed=point_seed(seed, index))
    codec = Codec.default()
    bus, recorder = memory_bus_pair(peer="recorder")  # the recorder never sends: the node hears nothing
    listener = open_log(log_path, clock="sim") if log_path is not None else None
    node = EngineNode(
        bus,  # type: ignore[arg-type]  # duck-typed transport: send/recv and the error counters
        codec,
        engine,
        scenario,
        ecu,
        mode=SimMode.LOCKSTEP,
        listener=listener,
    )
    try:
        node.run()
    finally:
        if listener is not None:
            listener.stop()
    per_cyl = rows_from_frames(iter(recorder.recv, None), duration_s - window_s, codec)
    setpoints = {f"set_{k}": point[k] for k in DESIGN_KEYS}
    return [SweepRow(point=index, cylinder=c, **setpoints, **per_cyl[c]) for c in range(1, N_CYL + 1)]


# --------------------------------------------------------------------------------------------- files


def _point_file(out_dir: Path, index: int) -> Path:
    return out_dir / "points" / f"{index:03d}.json"


def _load_point(path: Path, index: int, point: dict[str, float]) -> list[SweepRow] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("index") != index or data.get("point") != point:
        return None
    rows = data.get("rows")
    if not isinstance(rows, list) or len(rows) != N_CYL:
        return None
    try:
        return [SweepRow.from_mapping(row) for row in rows]
    except (KeyError, TypeError):
        return None


def _job(args: tuple[int, dict[str, float], int, float, float, str, str | None, str | None]) -> str:
    """One point on any worker; the point file's text (the sweep writes it: no shared disk needed)."""
    index, point, seed, duration_s, window_s, _out_dir, log_path, engine = args
    rows = run_point(
        index, point, seed=seed, duration_s=duration_s, window_s=window_s,
        log_path=Path(log_path) if log_path else None, engine=engine,
    )  # fmt: skip
    payload = {"index": index, "point": point, "rows": [dataclasses.asdict(row) for row in rows]}
    return json.dumps(payload, allow_nan=True) + "\n"


#: The program's name when run as a module (``hil`` passes ``hil sweep``).
SWEEP_PROG = "python -m bench.calibration.sweep"


T = TypeVar("T")


def _checked(name: str, tp: type[T], value: object, limits: Bounds) -> T:
    """``value`` as ``tp`` inside ``limits`` (common.config's rules), else :class:`SweepError` naming it."""
    return convert(tp, value, source=None, error=SweepError, where=name, rule=Rule(bounds=limits))


def run_sweep(
    points: int = 288,
    out_dir: str | Path = "sweep",
    seed: int = 0,
    workers: int | None = None,
    keep_logs: bool = False,
    progress: Callable[[int, int], None] | None = None,
    *,
    resume: bool = False,
    duration_s: float = DURATION_S,
    window_s: float = WINDOW_S,
    engine: str | None = None,
    dask: str | None = None,
) -> Path:
    """Run the calibration sweep and write ``out_dir/sweep.csv``.

    Parameters
    ----------
    points : int
        Number of operating points (1..10000); each gives six rows (one per cylinder).
    out_dir : str or Path
        Output directory (created).
    seed : int
        Sweep seed (design and plant seeds), non-negative.
    workers : int, optional
        Worker processes of the local pool (:class:`bench.executor.LocalPool`, default ``os.cpu_count()``);
        1 runs in this process.
    keep_logs : bool
        Also write each point's frames to ``out_dir/logs/point_NNN.blf``.
    progress : callable, optional
        Called as ``progress(done, total)`` (points) after each finished point and once at start.
    resume : bool
        Keep finished points of an earlier run with the same parameters (``out_dir/points/*.json``);
        without it, stale point files are removed first.
    duration_s : float
        Simulated time per point, s (the air path must be settled by ``duration_s - window_s``).
    window_s : float
        Averaging window at the end of each point, s.
    engine : str, optional
        A shipped engine's name or an engine file (default: the default engine); recorded in
        ``sweep.json``, so ``resume`` refuses a directory swept on another engine.
    dask : str, optional
        Run the points on Dask instead (:class:`bench.executor.DaskExecutor`: ``local:N`` or
        ``tcp://HOST:PORT``; not with ``workers``). With a remote cluster, ``keep_logs`` writes the logs
        on the workers' disks.

    Returns
    -------
    Path
        Path of the CSV.

    Raises
    ------
    SweepError
        Bad arguments (``--dask`` included), or ``resume`` on a directory made with other parameters.
    SweepRunError
        A point failed (finished points stay in ``out_dir/points`` for ``resume``).
    """
    points = _checked("points", int, points, Bounds(1, 10_000))
    seed = _checked("seed", int, seed, Bounds(0, 2**31 - 1))
    if workers is not None:
        workers = _checked("workers", int, workers, Bounds(1, 256))
    duration_s = _checked("duration_s", float, duration_s, Bounds(0.2, 600.0, "s"))
    window_s = _checked("window_s", float, window_s, Bounds(0.0, duration_s, "s", lo_open=True, hi_open=True))
    from emulator.config import EngineFileError, load_engine_file

    try:
        load_engine_file(engine)
    except EngineFileError as exc:
        raise SweepError(f"engine: {exc}") from None
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SweepError(f"{out}: exists and is not a directory")
    try:
        (out / "points").mkdir(parents=True, exist_ok=True)
        if keep_logs:
            (out / "logs").mkdir(exist_ok=True)
    except OSError as exc:
        raise SweepError(f"{out}: cannot create the output directory: {exc.strerror}") from None
    meta = {
        "format": _FORMAT_VERSION, "points": points, "seed": seed,
        "duration_s": duration_s, "window_s": window_s, "design": "maximin-lhs",
        "engine": engine or engines.DEFAULT,
    }  # fmt: skip
    meta_path = out / "sweep.json"
    if resume and meta_path.exists():
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
        except ValueError as exc:
            raise SweepError(f"{meta_path}: unreadable ({exc}); rerun without --resume") from exc
        if old != meta:
            raise SweepError(
                f"{meta_path}: made with {old}, not {meta}; rerun without --resume or use another --out"
            )
    if not resume:
        for stale in (out / "points").glob("*.json"):
            stale.unlink()
    write_atomic(meta_path, json.dumps(meta, sort_keys=True) + "\n")

    plan = design(points, seed)
    results: dict[int, list[SweepRow]] = {}
    todo = []
    for index, point in enumerate(plan):
        rows = _load_point(_point_file(out, index), index, point) if resume else None
        if rows is not None:
            results[index] = rows
        else:
            log = str(out / "logs" / f"point_{index:03d}.blf") if keep_logs else None
            todo.append((index, point, seed, duration_s, window_s, str(out), log, engine))
    done = len(results)
    if progress is not None:
        progress(done, points)
    from bench.executor import ExecutorError, make_executor

    n_workers = min(workers or os.cpu_count() or 1, max(1, len(todo)))
    try:
        executor = make_executor(workers=workers, dask=dask) if dask else make_executor(workers=n_workers)
    except ExecutorError as exc:
        raise SweepError(str(exc)) from None
    with executor:  # Ctrl-C, or SIGTERM under hil: no new point; the finished ones are kept
        for outcome in executor.run(_job, [(job[0], job) for job in todo]):
            if not outcome.ok:  # the executor cancels the points not started yet
                raise SweepRunError(f"point {outcome.key}: {outcome.error}")
            write_atomic(_point_file(out, outcome.key), outcome.value)
            done += 1
            if progress is not None:
                progress(done, points)
    all_rows: list[SweepRow] = []
    for index, point in enumerate(plan):
        rows = results.get(index) or _load_point(_point_file(out, index), index, point)
        if rows is None:
            raise SweepError(f"{_point_file(out, index)}: missing or corrupt after the run")
        all_rows.extend(rows)
    csv_path = out / "sweep.csv"
    return write_table(csv_path, all_rows)


def main(argv: Sequence[str] | None = None, *, prog: str = SWEEP_PROG, debug: bool = False) -> int:
    """``hil sweep``: :func:`bench.calibration.cli.sweep_main` (0; 2 bad arguments; 1 a point failed)."""
    from .cli import sweep_main

    return sweep_main(argv, prog=prog, debug=debug)


if __name__ == "__main__":
    sys.exit(main())
