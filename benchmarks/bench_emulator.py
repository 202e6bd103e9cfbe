"""Emulator figures over the embedded hub with a controller process attached.

1. lockstep speed: simulated seconds per wall second (goal >= 50x);
2. realtime lateness of cyclic and COMBUSTION frames, p50/p99/max in ms, at 1200 and 1500 rpm
   for ~5 s each (goal p99 <= 1 ms).

Prints one JSON line per measurement (taken from the emulator's ``--summary``).
Usage: ``python benchmarks/bench_emulator.py [--lockstep-s 20] [--realtime-s 5]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.nodes import NodeProcess, RunError
from transport.hub import Hub

REPO = Path(__file__).resolve().parents[1]


def scenario_file(directory: Path, speed_rpm: float, duration_s: float) -> Path:
    path = directory / f"bench-{int(speed_rpm)}.yaml"
    path.write_text(
        f"name: bench-{int(speed_rpm)}rpm\nduration_s: {duration_s}\nseed: 0\nsetpoints:\n"
        f"  - {{t: 0, speed_rpm: {speed_rpm}, charge_temp_K: 300, boost_bar: 1.5, phi: 0.7, egr: 0.25, "
        "ca50_ref: 8}\n",
        encoding="utf-8",
    )
    return path


def run(port: int, scenario: Path, mode: str, duration_s: float, directory: Path) -> dict:
    bus = ["-i", "socketcand", "-c", "hil0", "--bus-kwargs", "host=127.0.0.1", f"port={port}"]
    controller = NodeProcess("controller", bus, cwd=REPO)
    try:
        try:
            controller.wait_for("ready")
        except RunError as exc:
            raise SystemExit(f"controller did not start: {exc}") from None
        summary_path = directory / f"summary-{mode}.json"
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "emulator", "--scenario", str(scenario), "--mode", mode,
             "--duration", str(duration_s), "--summary", str(summary_path), *bus],
            cwd=REPO, check=True, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        process_wall_s = time.perf_counter() - started
    finally:
        controller.stop()
    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    summary["process_wall_s"] = round(process_wall_s, 3)
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--lockstep-s", type=float, default=20.0, help="simulated seconds of the lockstep run"
    )
    parser.add_argument("--realtime-s", type=float, default=5.0, help="seconds of each realtime run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, Hub(port=0) as hub:
        directory = Path(tmp)
        s = run(
            hub.port, scenario_file(directory, 1200, args.lockstep_s), "lockstep", args.lockstep_s, directory
        )
        print(json.dumps({
            "bench": "emulator_lockstep_speed", "speed_rpm": 1200, "sim_s": s["sim_time_s"],
            "wall_s": s["wall_time_s"], "speedup_x": s["speedup"], "goal_x": 50,
            "missed_commands": s["missed_commands"], "lockstep_wait_s": s["lockstep_wait_s"],
            "process_wall_s_incl_startup": s["process_wall_s"],
        }))  # fmt: skip
        for speed in (1200, 1500):
            s = run(
                hub.port,
                scenario_file(directory, speed, args.realtime_s),
                "realtime",
                args.realtime_s,
                directory,
            )
            print(json.dumps({
                "bench": "emulator_realtime_lateness", "speed_rpm": speed, "sim_s": s["sim_time_s"],
                "cyclic_ms": s["lateness_ms"]["cyclic"], "combustion_ms": s["lateness_ms"]["combustion"],
                "loop_latency_ms": s["loop_latency_ms"], "missed_commands": s["missed_commands"],
                "goal_p99_ms": 1.0,
            }))  # fmt: skip


if __name__ == "__main__":
    main()
