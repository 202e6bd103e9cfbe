"""A cangen flood at full speed on vcan0 during a realtime run: the engine keeps its schedule (no
lateness of a second or more: before the receive path was bounded it froze, 5.9 s with 100k frames
and 38 s under a paced flood), sheds the foreign traffic it has no time for and counts it.

The lateness figures themselves are printed, not asserted: speed goals are the benchmarks' (the goal
is p99 below 2 ms; inside user-mode Linux, one CPU and every system call trapped, a run without any
flood already stalls for 10-200 ms, and two CI runs here saw p50 1.5 and 4.1 ms, p99 15 and 46 ms).

The flood is a bus load, not a CPU load: on a bench the flooding device has a CPU of its own,
while here cangen shares the guest's one CPU with the engine, so it runs at the lowest priority
(``nice -n 19``); it still sends as fast as it is scheduled, far beyond what any CAN bus carries."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from bench.nodes import NodeProcess

CHANNEL = "vcan0"
REPO = Path(__file__).resolve().parents[2]
BUS = ["--interface", "socketcan", "--channel", CHANNEL]
LATENESS_MAX_MS = 1000.0  #: no freeze (the defect: 5.9 s and 38 s); the figures are printed


@pytest.mark.skipif(shutil.which("cangen") is None, reason="can-utils not installed")
def test_a_realtime_run_under_a_full_speed_cangen_flood_keeps_its_schedule_and_counts_what_it_shed(
    tmp_path: Path,
) -> None:
    log, summary = tmp_path / "engine.blf", tmp_path / "engine.json"
    emulator = NodeProcess(
        "emulator",
        ["--scenario", str(REPO / "scenarios" / "case1.yaml"), "--mode", "realtime", "--duration", "6",
         "--log", str(log), "--summary", str(summary), *BUS],
    )  # fmt: skip
    flood = None
    try:
        emulator.wait_for("ready")
        # random ids (11- and 29-bit), lengths and payloads, no gap between frames
        cangen = ["nice", "-n", "19", "cangen", CHANNEL, "-g", "0", "-e", "-I", "r", "-L", "r", "-D", "r"]
        cangen += ["-p", "1"]  # on a full queue: poll, do not give up
        flood = subprocess.Popen(cangen, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        emulator.wait_for("done", timeout_s=120)
        assert flood.poll() is None, "the flood stopped before the run ended"
    finally:
        if flood is not None:
            flood.terminate()
            flood.wait(10)
        code = emulator.stop()
    assert code == 0, emulator.stderr_lines[-5:]
    result = json.loads(summary.read_text())
    lateness = result["lateness_ms"]
    print(json.dumps({k: result[k] for k in ("lateness_ms", "foreign_frames", "frames_shed")}))  # the figures
    for kind in ("cyclic", "combustion"):
        assert lateness[kind]["max"] < LATENESS_MAX_MS, lateness
    assert result["foreign_frames"] + result["frames_shed"] > 10_000, result
    assert result["frames_shed"] > 0 and not result["stopped_early"]
