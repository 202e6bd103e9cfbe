"""A cangen flood at full speed on vcan0 during a realtime run: the engine keeps its schedule (no
lateness of a second or more: before the receive path was bounded it froze, 5.9 s with 100k frames
and 38 s under a paced flood).

By default the engine hears only the DBC's identifiers (acceptance filters, applied by the kernel on
SocketCAN), so a flood of random identifiers never reaches its receive queue; with ``--receive-all``
it reads the flood, sheds what it has no time for and counts it.

The lateness figures are printed, not asserted: speed goals are the benchmarks'
(``benchmarks/bench_flood.py`` under ``.ci/vcan/with-vcan`` measures them at full speed and at the frame
rates a CAN bus carries). Inside user-mode Linux the guest has one CPU, a 100 Hz tick and no kernel
preemption, and the kernel's own work on a full-speed flood (30,000 frames/s) shares that CPU.

The flood is a bus load, not a CPU load: on a bench the flooding device has a CPU of its own, while
here cangen shares the guest's one CPU with the engine, so it runs at the lowest priority (``nice -n
19``) and the engine, as on a HIL bench, under ``SCHED_FIFO`` (``--rt-priority``; the guest runs as root).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

from bench.nodes import NodeProcess

CHANNEL = "vcan0"
REPO = Path(__file__).resolve().parents[2]
BUS = ["--interface", "socketcan", "--channel", CHANNEL]
LATENESS_MAX_MS = 1000.0  #: no freeze (the defect: 5.9 s and 38 s); the figures are printed
BUS_FRAMES = Path(f"/sys/class/net/{CHANNEL}/statistics/tx_packets")
#: random ids (11- and 29-bit), lengths and payloads, no gap; on a full queue poll, do not give up
CANGEN = ["nice", "-n", "19", "cangen", CHANNEL, "-g", "0", "-e", "-I", "r", "-L", "r", "-D", "r", "-p", "1"]


def _flooded_run(tmp_path: Path, *extra: str) -> tuple[dict[str, Any], int]:
    """A 6 s realtime run of Case 1 under the flood: the engine's summary and the frames vcan0 carried."""
    summary = tmp_path / "engine.json"
    emulator = NodeProcess(
        "emulator",
        ["--scenario", str(REPO / "scenarios" / "case1.yaml"), "--mode", "realtime", "--duration", "6",
         "--log", str(tmp_path / "engine.blf"), "--summary", str(summary), *BUS, *extra],
    )  # fmt: skip
    flood = None
    try:
        emulator.wait_for("ready")
        before = int(BUS_FRAMES.read_text())
        flood = subprocess.Popen(CANGEN, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        emulator.wait_for("done", timeout_s=120)
        carried = int(BUS_FRAMES.read_text()) - before
        assert flood.poll() is None, "the flood stopped before the run ended"
    finally:
        if flood is not None:
            flood.terminate()
            flood.wait(10)
        code = emulator.stop()
    assert code == 0, emulator.stderr_lines[-5:]
    result = json.loads(summary.read_text())
    figures = {k: result[k] for k in ("lateness_ms", "foreign_frames", "frames_shed")}
    print(json.dumps({**figures, "bus_frames": carried}))  # the figures
    for kind in ("cyclic", "combustion"):
        assert result["lateness_ms"][kind]["max"] < LATENESS_MAX_MS, result["lateness_ms"]
    assert not result["stopped_early"]
    return result, carried


pytestmark = [
    pytest.mark.skipif(shutil.which("cangen") is None, reason="can-utils not installed"),
    pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (the user-mode Linux guest is)"),
]


def test_the_acceptance_filter_keeps_a_random_id_flood_out_of_the_engine_and_the_schedule_holds(
    tmp_path: Path,
) -> None:
    result, carried = _flooded_run(tmp_path, "--rt-priority", "50")
    own_frames = sum(result["frames_sent"].values())
    assert carried > 5 * own_frames, (carried, own_frames)  # a flood: the bus carried mostly cangen's
    # what passes is the few random ids that hit a DBC parameter group (PDU1: any destination)
    assert result["foreign_frames"] + result["frames_shed"] < 0.02 * carried, (result, carried)


def test_with_receive_all_the_engine_reads_the_flood_sheds_what_it_has_no_time_for_and_counts_it(
    tmp_path: Path,
) -> None:
    result, _ = _flooded_run(tmp_path, "--rt-priority", "50", "--receive-all")
    own_frames = sum(result["frames_sent"].values())
    assert result["foreign_frames"] + result["frames_shed"] > own_frames, result
    assert result["frames_shed"] > 0, result
