"""``hil bench``: timing and throughput figures from real runs, as one JSON document.

Measured, per transport (the embedded hub; ``vcan0`` when this machine has it):

- ``loop_latency_ms``: for each COMBUSTION frame, the wall time until the emulator receives the
  matching SOI_CMD (both stamps on the emulator side), realtime run at 1200 rpm, controller attached;
- ``lateness_ms``: how late cyclic and COMBUSTION frames leave against their scheduled instants,
  realtime at 1200 and 1500 rpm;
- ``lockstep_speedup``: simulated seconds per wall second of a lockstep run with the controller, per
  transport, and ``in_process`` (both nodes in one process on an in-memory bus, :mod:`bench.inprocess`);
- ``plant_speedup``: the plant alone (``benchmarks/bench_plant.py``), and engine cycles per second;
- ``bus_load``: frames per second by message and the share of a 250 and a 500 kbit/s bus, for an
  extended data frame of 8 bytes: 131 bits without stuffing, 159 with worst-case bit stuffing.

Figures are distributions (p50/p99/max) from one machine; nothing here asserts a goal.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, TextIO

import yaml

from transport import hub_config, vcan_available
from transport.hub import Hub

from .run import run_scenario

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
FRAME_BITS = 131  #: extended (29-bit) data frame, 8 data bytes, no stuffing, incl. 3-bit interframe space
FRAME_BITS_STUFFED = 159  #: the same with worst-case bit stuffing
GOALS = {"loop_latency_p99_ms": 1.0, "lateness_p99_ms": 1.0, "lockstep_speedup": 50.0, "plant_speedup": 100.0}


def _scenario(directory: Path, speed_rpm: float, duration_s: float) -> Path:
    path = directory / f"steady-{int(speed_rpm)}.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "name": f"bench-steady-{int(speed_rpm)}rpm",
                "duration_s": duration_s,
                "seed": 0,
                "setpoints": [
                    {
                        "t": 0,
                        "speed_rpm": speed_rpm,
                        "charge_temp_K": 300,
                        "boost_bar": 2.0,
                        "phi": 0.7,
                        "egr": 0.25,
                        "ca50_ref": 8,
                    },
                ],
            }  # fmt: skip
        ),
        encoding="utf-8",
    )
    return path


def machine() -> dict[str, Any]:
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }


def bus_load(frames_per_s: dict[str, float]) -> dict[str, Any]:
    total = sum(frames_per_s.values())
    out: dict[str, Any] = {
        "frames_per_s": round(total, 1),
        "by_message": {k: round(v, 1) for k, v in frames_per_s.items()},
    }
    for rate in (250_000, 500_000):
        out[f"percent_{rate // 1000}k"] = round(100.0 * total * FRAME_BITS / rate, 2)
        out[f"percent_{rate // 1000}k_worst_stuffing"] = round(100.0 * total * FRAME_BITS_STUFFED / rate, 2)
    return out


def _frames_per_s(emulator: dict[str, Any], controller: dict[str, Any], sim_s: float) -> dict[str, float]:
    rates = {name: n / sim_s for name, n in emulator["frames_sent"].items()}
    for name, n in emulator["frames_received"].items():  # the controller's frames, as the engine saw them
        rates[name] = rates.get(name, 0.0) + n / sim_s
    return dict(sorted(rates.items()))


def _script(name: str, *args: str) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, str(BENCHMARKS / name), *args, "--json"], capture_output=True, text=True, check=True
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def _lockstep_figures(emulator: dict[str, Any]) -> dict[str, Any]:
    """A lockstep run's speed from the emulator's summary (wall seconds, simulated s per wall s)."""
    return {
        "speedup": emulator["speedup"],
        "engine_cycles_per_s": round(emulator["engine_cycles"] / emulator["wall_time_s"], 1),
        "lockstep_wait_s": emulator["lockstep_wait_s"],
        "wall_time_s": emulator["wall_time_s"],
    }


def run_bench(
    transports: list[str],
    *,
    progress: TextIO | None = None,
    realtime_s: float = 5.0,
    engine_file: str | None = None,
) -> dict[str, Any]:
    """Run every measurement (see the module docstring) on ``engine_file`` (a shipped engine's name or
    a file; default: the default engine) and return the JSON document."""
    doc: dict[str, Any] = {"machine": machine(), "loop_latency_ms": {}, "lateness_ms": {}, "goals": GOALS}
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as tmp:
        work = Path(tmp)
        for transport in transports:
            hub: Hub | None = None
            if transport == "vcan":
                if not vcan_available():
                    doc["loop_latency_ms"]["vcan"] = None
                    continue
                bus: dict[str, Any] = {"interface": "socketcan", "channel": "vcan0"}
            else:
                hub = Hub(port=0).start()
                bus = hub_config(hub.port)
            try:
                lateness: dict[str, Any] = {}
                for speed in (1200, 1500):
                    if progress:
                        progress.write(f"hil bench: {transport}: realtime {realtime_s:g} s at {speed} rpm\n")
                    result = run_scenario(
                        _scenario(work, speed, realtime_s), "adaptive", work / f"{transport}-rt-{speed}",
                        mode="realtime", bus=bus, engine_file=engine_file,
                    )  # fmt: skip
                    lateness[str(speed)] = result.emulator["lateness_ms"]
                    if speed == 1200:
                        doc["loop_latency_ms"][transport] = result.emulator["loop_latency_ms"]
                        doc.setdefault(
                            "bus_load",
                            bus_load(_frames_per_s(result.emulator, result.controller, realtime_s)),
                        )
                doc["lateness_ms"][transport] = lateness
                if progress:
                    progress.write(f"hil bench: {transport}: lockstep case1 (20 s simulated)\n")
                result = run_scenario(
                    ROOT / "scenarios" / "case1.yaml", "adaptive", work / f"{transport}-ls", bus=bus,
                    engine_file=engine_file,
                )
                doc.setdefault("lockstep_speedup", {})[transport] = _lockstep_figures(result.emulator)
            finally:
                if hub is not None:
                    hub.stop()
        if progress:
            progress.write("hil bench: in process: lockstep case1 (20 s simulated)\n")
        case1 = ROOT / "scenarios" / "case1.yaml"
        result = run_scenario(
            case1, "adaptive", work / "in-process", in_process=True, engine_file=engine_file
        )
        doc.setdefault("lockstep_speedup", {})["in_process"] = _lockstep_figures(result.emulator)
    if progress:
        progress.write("hil bench: plant alone and controller processing\n")
    doc["plant_speedup"] = _script("bench_plant.py", "--seconds", "20")
    controller = BENCHMARKS / "bench_controller.py"
    if controller.exists():
        doc["controller_processing_ms"] = _script("bench_controller.py")
    return doc
