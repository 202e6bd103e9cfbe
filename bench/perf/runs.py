"""One repeat of each measurement of ``hil bench`` (see :mod:`bench.perf`): realtime and lockstep runs
of both nodes over a bus, lockstep in one process, the plant alone, and a campaign's runs per second.

Every function returns one repeat's record: the figures it measured and its :class:`~bench.perf.stats.Meter`
record (wall, CPU of this process and of the nodes, load before and after).
"""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

from .stats import Meter

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS = ROOT / "benchmarks"
FRAME_BITS = 131  #: extended (29-bit) data frame, 8 data bytes, no stuffing, incl. 3-bit interframe space
FRAME_BITS_STUFFED = 159  #: the same with worst-case bit stuffing
BASELINE_S = 1.0  #: simulated seconds of the start-up baseline run (lockstep CPU per simulated second)
#: The steady operating point of every speed (Case 1's second point but at each speed).
STEADY_POINT = {"charge_temp_K": 300, "boost_bar": 2.0, "phi": 0.7, "egr": 0.25, "ca50_ref": 8}


def steady_scenario(directory: Path, speed_rpm: float, duration_s: float) -> Path:
    """A scenario file holding :data:`STEADY_POINT` at ``speed_rpm`` for ``duration_s`` simulated seconds."""
    path = directory / f"steady-{int(speed_rpm)}-{duration_s:g}s.yaml"
    if not path.exists():
        doc = {
            "name": f"bench-steady-{int(speed_rpm)}rpm",
            "duration_s": duration_s,
            "seed": 0,
            "setpoints": [{"t": 0, "speed_rpm": speed_rpm, **STEADY_POINT}],
        }
        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


@contextmanager
def quiet_gc() -> Iterator[None]:
    """No collection of this process's garbage while a run is measured (the embedded hub's thread runs in
    this process): everything alive is frozen out of the collector, collection is off, and both are undone
    (and a collection run) afterwards."""
    was = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was:
            gc.enable()
        gc.collect()


def _thread_cpu_s(thread: threading.Thread | None) -> float | None:
    """CPU seconds a running thread of this process has used (Linux: its per-thread CPU clock)."""
    ident = getattr(thread, "ident", None)
    if ident is None or not hasattr(time, "pthread_getcpuclockid"):
        return None
    try:
        return time.clock_gettime(time.pthread_getcpuclockid(ident))
    except OSError:
        return None


def bus_run(
    scenario: Path,
    out: Path,
    mode: str,
    bus: dict[str, Any],
    hub: Any,
    engine_file: str | None,
    controller_args: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Both nodes as processes on ``bus``, with the controller (adaptive law, ``controller_args``
    added to its command line); no scoring, no plots.

    Returns the emulator's and the controller's summaries and the meter record, with the hub thread's
    CPU seconds when the bus is the embedded hub.
    """
    from .. import run as bench_run
    from ..nodes import RunSpec, prepare_nodes

    spec = RunSpec(scenario, "adaptive", out, mode, engine_file, extra_controller_args=controller_args)
    prepare_nodes(spec, outputs=False)
    out.mkdir(parents=True, exist_ok=True)
    hub_thread = getattr(hub, "_thread", None)
    hub0 = _thread_cpu_s(hub_thread)
    with quiet_gc(), Meter() as meter:
        emulator, controller, _ = bench_run._run_processes(spec, bus, None)
    hub1 = _thread_cpu_s(hub_thread)
    record = meter.record
    if hub0 is not None and hub1 is not None:
        record["hub_cpu_s"] = round(hub1 - hub0, 4)
    return {"emulator": emulator, "controller": controller, "meter": record}


def realtime_figures(run: dict[str, Any]) -> dict[str, float | None]:
    """The realtime figures of one run: loop latency and lateness percentiles, ms."""
    emu = run["emulator"]
    out: dict[str, float | None] = {}
    for key, dist in (
        ("loop_latency", emu["loop_latency_ms"]),
        ("lateness_cyclic", emu["lateness_ms"]["cyclic"]),
        ("lateness_combustion", emu["lateness_ms"]["combustion"]),
    ):
        for q in ("p50", "p99", "max"):
            out[f"{key}_{q}_ms"] = dist[q] if dist else None
    return out


def lockstep_figures(
    emu: dict[str, Any], meter: dict[str, Any], *, cpu_s: float | None, baseline: tuple[float, float]
) -> dict[str, Any]:
    """A lockstep run's speed: simulated s per wall s (the node's own clock, start-up excluded), engine
    cycles per wall second, and CPU milliseconds of every process involved per simulated second.

    :param baseline: (CPU s, simulated s) of a short run of the same kind: the processes' start-up (imports,
        the DBC, compiled kernels) is in both and cancels: (cpu - cpu_base) / (sim - sim_base).
    """
    sim, wall = emu["sim_time_s"], emu["wall_time_s"]
    out = {
        "speedup": sim / wall if wall > 0 else None,
        "engine_cycles_per_s": emu["engine_cycles"] / wall if wall > 0 else None,
        "lockstep_wait_s": emu.get("lockstep_wait_s"),
        "frames_sent": sum(emu["frames_sent"].values()),
    }
    if cpu_s is not None and sim > baseline[1]:
        out["cpu_ms_per_sim_s"] = (cpu_s - baseline[0]) / (sim - baseline[1]) * 1e3
    return out


def bus_cpu_s(meter: dict[str, Any]) -> float:
    """CPU seconds of both nodes and the hub thread in a bus run (start-up of the nodes included)."""
    return meter["children_cpu_s"] + meter.get("hub_cpu_s", 0.0)


def in_process_run(scenario: Path, out: Path, engine_file: str | None) -> dict[str, Any]:
    """Both nodes in this process (lockstep, in-memory bus, :mod:`bench.inprocess`): summaries + meter."""
    from ..inprocess import run_in_process
    from ..nodes import RunSpec

    spec = RunSpec(scenario, "adaptive", out, "lockstep", engine_file)
    out.mkdir(parents=True, exist_ok=True)
    with quiet_gc(), Meter() as meter:
        emulator, controller = run_in_process(spec)
    return {"emulator": emulator, "controller": controller, "meter": meter.record}


def campaign_repeat(scenario: Path, out: Path, runs: int, engine_file: str | None) -> dict[str, Any]:
    """A campaign worker's throughput: ``runs`` in-process runs of ``scenario`` back to back (each its
    own log and summaries, as a campaign writes them), runs per wall and per CPU second."""
    from ..inprocess import run_in_process
    from ..nodes import RunSpec

    with Meter() as meter:
        for k in range(runs):
            (out / f"run-{k}").mkdir(parents=True, exist_ok=True)
            run_in_process(RunSpec(scenario, "adaptive", out / f"run-{k}", "lockstep", engine_file))
    rec = meter.record
    return {
        "runs": runs,
        "runs_per_s": runs / rec["wall_s"],
        "runs_per_cpu_s": runs / rec["cpu_s"] if rec["cpu_s"] > 0 else None,
        "meter": rec,
    }


def plant_repeat(speed_rpm: float, seconds: float, split_seconds: float) -> dict[str, Any]:
    """The plant alone (``benchmarks/bench_plant.py`` in its own process): speed and the cost split."""
    path = os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH"))))
    with Meter() as meter:
        proc = subprocess.run(
            [sys.executable, str(BENCHMARKS / "bench_plant.py"), "--seconds", f"{seconds:g}",
             "--split-seconds", f"{split_seconds:g}", "--rpm", f"{speed_rpm:g}", "--json"],
            capture_output=True, text=True, check=True, cwd=ROOT,
            env={**os.environ, "PYTHONPATH": path},
        )  # fmt: skip
    return {**json.loads(proc.stdout.strip().splitlines()[-1]), "meter": meter.record}


def controller_repeat(frames: int) -> dict[str, Any]:
    """Controller processing per COMBUSTION frame, every law (``benchmarks/bench_controller.py`` in its
    own process): ``<law>_p50_ms`` and ``<law>_p99_ms``."""
    path = os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH"))))
    with Meter() as meter:
        proc = subprocess.run(
            [sys.executable, str(BENCHMARKS / "bench_controller.py"), "--frames", str(frames), "--json"],
            capture_output=True, text=True, check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": path},
        )  # fmt: skip
    laws = json.loads(proc.stdout.strip().splitlines()[-1])
    out: dict[str, Any] = {f"{law}_{q}_ms": r[f"{q}_ms"] for law, r in laws.items() for q in ("p50", "p99")}
    return {**out, "meter": meter.record}


def bus_load(emulator: dict[str, Any]) -> dict[str, Any]:
    """Frames per second by message (sent and received by the engine) and the share of a 250 and a
    500 kbit/s bus for extended 8-byte frames (:data:`FRAME_BITS`, :data:`FRAME_BITS_STUFFED`)."""
    sim_s = emulator["sim_time_s"]
    rates = {name: n / sim_s for name, n in emulator["frames_sent"].items()}
    for name, n in emulator["frames_received"].items():
        rates[name] = rates.get(name, 0.0) + n / sim_s
    total = sum(rates.values())
    out: dict[str, Any] = {
        "frames_per_s": round(total, 1),
        "by_message": {k: round(v, 1) for k, v in sorted(rates.items())},
    }
    for rate in (250_000, 500_000):
        out[f"percent_{rate // 1000}k"] = round(100.0 * total * FRAME_BITS / rate, 2)
        out[f"percent_{rate // 1000}k_worst_stuffing"] = round(100.0 * total * FRAME_BITS_STUFFED / rate, 2)
    return out
