"""Steady-state calibration sweep: the emulator node at fixed SOI over the paper's Table 2 ranges.

Each operating point of a seeded, space-filling design (maximin Latin hypercube) runs the real engine
node (:class:`emulator.node.EngineNode`) in lockstep with the ECU's calibration-tool SOI override
(every cylinder injects at the point's SOI from cycle 2 on; no controller). The node's frames are
recorded in memory exactly as a bus logger would see them, decoded with the shared codec, and the
last ``window_s`` seconds of simulated time are averaged per cylinder. Nothing is read from the plant
directly: a table with the same columns can be produced from a real engine's logs.

Output
------
``DIR/sweep.csv`` -- one row per operating point and cylinder, sorted by point then cylinder, with a
header line. Columns (units):

==================== ======== ==========================================================================
column               unit     meaning
==================== ======== ==========================================================================
point                -        index of the operating point in the design (0-based)
cylinder             -        cylinder number 1..6
set_speed_rpm        rpm      design: engine speed setpoint
set_charge_temp_K    K        design: intake manifold (charge) temperature setpoint
set_boost_bar        bar      design: intake manifold pressure setpoint, absolute
set_phi              -        design: fuel equivalence ratio setpoint
set_egr              -        design: EGR fraction setpoint (0..1)
set_soi_cad          CAD aTDC design: SOI override
speed_rpm            rpm      measured, EEC1.EngineSpeed, window mean
p_im_kpa             kPa      measured, AIRPATH.IntakeManifoldPressure (absolute), window mean
p_im_drift_kpa       kPa      steadiness: mean P_im over the second half of the window minus the first
t_im_K               K        measured, AIRPATH.IntakeManifoldTemp, window mean
x_o2_im              -        measured, AIRPATH.IntakeO2Fraction (mass fraction), window mean
x_o2_em              -        measured, AIRPATH.ExhaustO2Fraction (mass fraction), window mean
phi                  -        measured, AIRPATH.EquivalenceRatio, window mean
soi_cad              CAD aTDC analyser, COMBUSTION.SOI (applied SOI), mean over the cylinder's events
ca50_cad             CAD aTDC analyser, COMBUSTION.CA50 (valid events only), mean
ca50_std_cad         CAD      analyser, cycle-to-cycle standard deviation of COMBUSTION.CA50
ca50_drift_cad       CAD      steadiness: mean CA50 over the second half of the window minus the first
soc_cad              CAD aTDC analyser, COMBUSTION_DETAIL.SOC, mean
burn_duration_cad    CAD      analyser, COMBUSTION_DETAIL.BurnDuration, mean
n_events             -        number of valid combustion events of the cylinder in the window
egr_true             -        truth, SIM_TRUTH page 0 EGR (fraction), mean
x_r_true             -        truth, SIM_TRUTH page 0 ResidualFraction, mean
p_ivc_bar_true       bar      truth, SIM_TRUTH page 0 PIVC (absolute), mean
t_ivc_K_true         K        truth, SIM_TRUTH page 0 TIVC, mean
x1_true              -        truth, SIM_TRUTH page 1 X1, mean
x2_true              -        truth, SIM_TRUTH page 1 X2, mean
ca50_true_cad        CAD aTDC truth, SIM_TRUTH page 1 CA50 (without measurement noise), mean
==================== ======== ==========================================================================

Intermediate files: ``DIR/sweep.json`` (the sweep's parameters, checked on ``--resume``),
``DIR/points/NNN.json`` (one finished point, written atomically; ``--resume`` skips these) and, with
``--keep-logs``, ``DIR/logs/point_NNN.blf`` (every frame of the point, simulated-time stamps).

Determinism: the design depends only on ``(points, seed)``, each point's plant seed only on
``(seed, point)``, and the lockstep node only on its seed, so the same arguments give the same CSV
bytes whatever the number of workers.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import can
import numpy as np

from dbc import Codec

#: Paper Table 2 ranges as (scenario key, low, high, unit). ``soi_cad`` is the ECU override.
RANGES: tuple[tuple[str, float, float, str], ...] = (
    ("speed_rpm", 1200.0, 1500.0, "rpm"),
    ("charge_temp_K", 302.52, 333.29, "K"),
    ("boost_bar", 1.43, 2.97, "bar absolute"),
    ("phi", 0.5, 0.9, "-"),
    ("egr", 0.0, 0.5, "fraction"),
    ("soi_cad", -10.0, 0.0, "CAD aTDC"),
)
DESIGN_KEYS: tuple[str, ...] = tuple(r[0] for r in RANGES)

#: Default simulated time per point (s) and the averaging window at its end (s). Checked with
#: ``benchmarks/bench_sweep.py --check-settling`` (Table 2 corners, window means vs. a 30-s run): with the
#: plant at the time of writing the worst differences are 0.008 CAD CA50, 0.08 K T_IVC, 0.3 kPa P_im at 12 s,
#: against 0.07 CAD, 0.5 K, 6.7 kPa at 8 s (high-EGR points still settle at 8 s). Re-check after plant
#: changes; the ``*_drift_*`` columns flag unsettled points in every sweep.
DURATION_S = 12.0
WINDOW_S = 2.0

COLUMNS: tuple[str, ...] = (
    "point", "cylinder",
    "set_speed_rpm", "set_charge_temp_K", "set_boost_bar", "set_phi", "set_egr", "set_soi_cad",
    "speed_rpm", "p_im_kpa", "p_im_drift_kpa", "t_im_K", "x_o2_im", "x_o2_em", "phi",
    "soi_cad", "ca50_cad", "ca50_std_cad", "ca50_drift_cad", "soc_cad", "burn_duration_cad", "n_events",
    "egr_true", "x_r_true", "p_ivc_bar_true", "t_ivc_K_true", "x1_true", "x2_true", "ca50_true_cad",
)  # fmt: skip
_INT_COLUMNS = frozenset({"point", "cylinder", "n_events"})
N_CYL = 6
_FORMAT_VERSION = 1


class SweepError(ValueError):
    """Bad sweep arguments or an inconsistent output directory; the text is one line for the user."""


class SweepRunError(RuntimeError):
    """An operating point failed to run (plant, engine file or node error); names the point."""


# --------------------------------------------------------------------------------------------- design


def maximin_lhs(n: int, dims: int, seed: int, candidates: int = 32) -> np.ndarray:
    """Maximin Latin hypercube on the unit cube.

    Draws ``candidates`` random Latin hypercubes (each dimension has exactly one point per stratum
    ``[k/n, (k+1)/n)``, jittered inside it) from ``numpy.random.default_rng(seed)`` and keeps the one
    whose smallest pairwise distance is largest.

    Parameters
    ----------
    n : int
        Number of points (>= 1).
    dims : int
        Number of dimensions (>= 1).
    seed : int
        Seed; the result depends only on ``(n, dims, seed, candidates)``.
    candidates : int
        Number of Latin hypercubes compared.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, dims)``, values in [0, 1) (dimensionless).
    """
    rng = np.random.default_rng(seed)
    best: np.ndarray | None = None
    best_d = -1.0
    for _ in range(candidates):
        perm = np.argsort(rng.random((dims, n)), axis=1).T  # (n, dims): one stratum per point
        u = (perm + rng.random((n, dims))) / n
        if n > 1:
            diff = u[:, None, :] - u[None, :, :]
            d2 = np.einsum("ijk,ijk->ij", diff, diff)
            np.fill_diagonal(d2, np.inf)
            dmin = float(np.sqrt(d2.min()))
        else:
            dmin = 0.0
        if dmin > best_d:
            best, best_d = u, dmin
    assert best is not None
    return best


def design(points: int = 288, seed: int = 0) -> list[dict[str, float]]:
    """Operating points over the paper's Table 2 ranges (maximin Latin hypercube).

    Parameters
    ----------
    points : int
        Number of operating points.
    seed : int
        Design seed (non-negative).

    Returns
    -------
    list of dict
        One dict per point with keys ``speed_rpm`` (rpm), ``charge_temp_K`` (K), ``boost_bar`` (bar
        absolute), ``phi`` (-), ``egr`` (fraction), ``soi_cad`` (CAD aTDC), rounded to 6 decimals.
    """
    u = maximin_lhs(points, len(RANGES), seed)
    out = []
    for row in u:
        out.append(
            {
                key: round(lo + (hi - lo) * float(x), 6)
                for (key, lo, hi, _), x in zip(RANGES, row, strict=True)
            }
        )
    return out


# --------------------------------------------------------------------------------------------- one point


class _MemoryBus:
    """The node's transport for a sweep: records every frame sent, never receives anything."""

    def __init__(self) -> None:
        self.frames: list[can.Message] = []
        self.send_errors = 0
        self.recv_errors = 0
        self.reopens = 0
        self.last_error = ""

    def send(self, msg: can.Message) -> bool:
        self.frames.append(msg)
        return True

    def recv(self, timeout: float | None = None) -> None:
        return None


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
    frames: Sequence[can.Message], t_from_s: float, codec: Codec | None = None
) -> dict[int, dict[str, float]]:
    """Average decoded frames with timestamp >= ``t_from_s`` into one result per cylinder.

    Parameters
    ----------
    frames : sequence of can.Message
        Frames as logged on the bus (timestamps in s).
    t_from_s : float
        Start of the averaging window, s (same clock as the timestamps).
    codec : Codec, optional
        Codec to decode with (default :meth:`Codec.default`).

    Returns
    -------
    dict
        Cylinder (1..6) -> measured, analyser and truth columns of :data:`COLUMNS` (units there).
    """
    codec = codec or Codec.default()
    air: dict[str, list[float]] = {k: [] for k in ("p_im_kpa", "t_im_K", "x_o2_im", "x_o2_em", "phi")}
    speed: list[float] = []
    p_im_t: list[tuple[float, float]] = []
    ca50_t: dict[int, list[tuple[float, float]]] = {c: [] for c in range(1, N_CYL + 1)}
    cyl: dict[int, dict[str, list[float]]] = {
        c: {k: [] for k in ("soi", "ca50", "soc", "bd", "egr", "xr", "pivc", "tivc", "x1", "x2", "ca50t")}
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
    for msg in frames:
        if msg.timestamp < t_from_s or codec.name_of(msg.arbitration_id) not in wanted:
            continue
        d = codec.decode(msg)
        s = d.signals
        if d.name == "EEC1":
            speed.append(float(s["EngineSpeed"]))
        elif d.name == "AIRPATH":
            for sig, key in airpath.items():
                air[key].append(float(s[sig]))
            p_im_t.append((float(msg.timestamp), float(s["IntakeManifoldPressure"])))
        elif d.name == "COMBUSTION":
            c = int(s["Cylinder"])
            last_valid[c] = int(s["CA50Valid"]) == 1
            if last_valid[c]:
                cyl[c]["soi"].append(float(s["SOI"]))
                cyl[c]["ca50"].append(float(s["CA50"]))
                ca50_t[c].append((float(msg.timestamp), float(s["CA50"])))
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
                for sig, key in (("X1", "x1"), ("X2", "x2"), ("CA50", "ca50t")):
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
            "x1_true": _mean(v["x1"]),
            "x2_true": _mean(v["x2"]),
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
) -> list[dict[str, float]]:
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
        Write every frame to this log file (any :class:`can.Logger` format, e.g. ``.blf``).

    Returns
    -------
    list of dict
        Six rows (cylinders 1..6) with every column of :data:`COLUMNS`.
    """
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
    plant_cfg, ecu = load_engine_file(None)
    ecu = dataclasses.replace(ecu, soi_override_cad=point["soi_cad"])
    engine = Engine(plant_cfg, seed=point_seed(seed, index))
    codec = Codec.default()
    bus = _MemoryBus()
    listener = can.Logger(str(log_path)) if log_path is not None else None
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
    per_cyl = rows_from_frames(bus.frames, duration_s - window_s, codec)
    rows = []
    for c in range(1, N_CYL + 1):
        row: dict[str, float] = {"point": index, "cylinder": c}
        row.update({f"set_{k}": point[k] for k in DESIGN_KEYS})
        row.update(per_cyl[c])
        rows.append(row)
    return rows


# --------------------------------------------------------------------------------------------- files


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _point_file(out_dir: Path, index: int) -> Path:
    return out_dir / "points" / f"{index:03d}.json"


def _fmt(column: str, value: float) -> str:
    if column in _INT_COLUMNS:
        return str(int(value))
    if not math.isfinite(value):
        return "nan"
    return format(float(value), ".9g")


def write_csv(path: Path, rows: Sequence[dict[str, float]]) -> None:
    """Write sweep rows to ``path`` atomically, in :data:`COLUMNS` order, floats to 9 significant digits."""
    lines = [",".join(COLUMNS)]
    for row in rows:
        lines.append(",".join(_fmt(col, row[col]) for col in COLUMNS))
    _write_atomic(path, "\n".join(lines) + "\n")


def _load_point(path: Path, index: int, point: dict[str, float]) -> list[dict[str, float]] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("index") != index or data.get("point") != point:
        return None
    rows = data.get("rows")
    if not isinstance(rows, list) or len(rows) != N_CYL:
        return None
    return rows


def _job(args: tuple[int, dict[str, float], int, float, float, str, str | None]) -> int:
    index, point, seed, duration_s, window_s, out_dir, log_path = args
    rows = run_point(
        index, point, seed=seed, duration_s=duration_s, window_s=window_s,
        log_path=Path(log_path) if log_path else None,
    )  # fmt: skip
    payload = {"index": index, "point": point, "rows": rows}
    _write_atomic(_point_file(Path(out_dir), index), json.dumps(payload, allow_nan=True) + "\n")
    return index


def _check_int(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise SweepError(f"{name}: expected an integer in {lo}..{hi}, but got {value!r}")
    return value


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
        Worker processes (default ``os.cpu_count()``); 1 runs in this process.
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

    Returns
    -------
    Path
        Path of the CSV.

    Raises
    ------
    SweepError
        Bad arguments, or ``resume`` on a directory made with other parameters.
    SweepRunError
        A point failed (finished points stay in ``out_dir/points`` for ``resume``).
    """
    points = _check_int("points", points, 1, 10_000)
    seed = _check_int("seed", seed, 0, 2**31 - 1)
    if workers is not None:
        workers = _check_int("workers", workers, 1, 256)
    if not (math.isfinite(duration_s) and 0.2 <= duration_s <= 600.0):
        raise SweepError(f"duration_s: expected 0.2..600 s, but got {duration_s!r}")
    if not (math.isfinite(window_s) and 0.0 < window_s < duration_s):
        raise SweepError(
            f"window_s: expected 0 < window_s < duration_s ({duration_s:g} s), but got {window_s!r}"
        )
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SweepError(f"{out}: exists and is not a directory")
    (out / "points").mkdir(parents=True, exist_ok=True)
    if keep_logs:
        (out / "logs").mkdir(exist_ok=True)
    meta = {
        "format": _FORMAT_VERSION, "points": points, "seed": seed,
        "duration_s": duration_s, "window_s": window_s, "design": "maximin-lhs",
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
    _write_atomic(meta_path, json.dumps(meta, sort_keys=True) + "\n")

    plan = design(points, seed)
    results: dict[int, list[dict[str, float]]] = {}
    todo = []
    for index, point in enumerate(plan):
        rows = _load_point(_point_file(out, index), index, point) if resume else None
        if rows is not None:
            results[index] = rows
        else:
            log = str(out / "logs" / f"point_{index:03d}.blf") if keep_logs else None
            todo.append((index, point, seed, duration_s, window_s, str(out), log))
    done = len(results)
    if progress is not None:
        progress(done, points)
    n_workers = min(workers or os.cpu_count() or 1, max(1, len(todo)))
    if n_workers == 1:
        for job in todo:
            try:
                _job(job)
            except Exception as exc:
                raise SweepRunError(f"point {job[0]}: {type(exc).__name__}: {exc}") from exc
            done += 1
            if progress is not None:
                progress(done, points)
    else:
        with cf.ProcessPoolExecutor(max_workers=n_workers) as pool:
            futures = {pool.submit(_job, job): job[0] for job in todo}
            for fut in cf.as_completed(futures):
                try:
                    fut.result()
                except Exception as exc:
                    for other in futures:
                        other.cancel()
                    raise SweepRunError(f"point {futures[fut]}: {type(exc).__name__}: {exc}") from exc
                done += 1
                if progress is not None:
                    progress(done, points)
    all_rows: list[dict[str, float]] = []
    for index, point in enumerate(plan):
        rows = results.get(index) or _load_point(_point_file(out, index), index, point)
        if rows is None:
            raise SweepError(f"{_point_file(out, index)}: missing or corrupt after the run")
        all_rows.extend(rows)
    csv_path = out / "sweep.csv"
    write_csv(csv_path, all_rows)
    return csv_path


# --------------------------------------------------------------------------------------------- CLI


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(prog: str = "hil sweep") -> argparse.ArgumentParser:
    """Argument parser of the ``hil sweep`` subcommand."""
    p = _Parser(prog=prog, description="Steady-state calibration sweep over the paper's Table 2 ranges.")
    p.add_argument("--points", type=int, default=288, help="operating points (default 288)")
    p.add_argument("--out", default="sweep", help="output directory (default ./sweep)")
    p.add_argument("--seed", type=int, default=0, help="design and plant seed (default 0)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--keep-logs", action="store_true", help="write DIR/logs/point_NNN.blf")
    p.add_argument("--resume", action="store_true", help="skip points already finished in DIR/points")
    p.add_argument("--duration", type=float, default=DURATION_S, help=f"s per point (default {DURATION_S:g})")
    p.add_argument(
        "--window", type=float, default=WINDOW_S, help=f"averaging window, s (default {WINDOW_S:g})"
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``hil sweep``: run the sweep, progress and ETA on stderr, the CSV path on stdout.

    Returns
    -------
    int
        0 on success, 2 on bad arguments, 1 when a point fails to run.
    """
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    first: list[int] = []

    tty = sys.stderr.isatty()
    last_line = [-1]

    def report(done: int, total: int) -> None:
        if not first:
            first.append(done)
        elapsed = time.perf_counter() - t0
        ran = done - first[0]
        eta = f"{elapsed / ran * (total - done):.0f} s" if ran else "?"
        text = f"sweep: {done} / {total} points, {elapsed:.1f} s elapsed, ETA {eta}"
        if tty:
            sys.stderr.write(f"\r{text:<70}" + ("\n" if done == total else ""))
        elif done == total or done * 10 // total != last_line[0]:  # a log file: about every 10 %
            last_line[0] = done * 10 // total
            sys.stderr.write(text + "\n")
        sys.stderr.flush()

    try:
        path = run_sweep(
            args.points, args.out, args.seed, args.workers, args.keep_logs, report,
            resume=args.resume, duration_s=args.duration, window_s=args.window,
        )  # fmt: skip
    except SweepError as exc:
        sys.stderr.write(f"hil sweep: error: {exc}\n")
        return 2
    except SweepRunError as exc:
        sys.stderr.write(f"\nhil sweep: error: {exc} (finished points are kept; rerun with --resume)\n")
        return 1
    sys.stdout.write(f"{path}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
