"""End to end on vcan0: emulator and controller as two processes, recorded, scored (``hil run``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import can

from dbc import Codec

ROOT = Path(__file__).resolve().parents[2]
FIRING = (1, 5, 3, 6, 2, 4)


def test_hil_run_over_vcan0_records_scores_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "emulator.bench.cli", "run", str(ROOT / "scenarios" / "case2.yaml"),
         "--law", "feedforward", "--duration", "2", "--out", str(out),
         "--interface", "socketcan", "--channel", "vcan0"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "socketcan vcan0" in proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["law"] == "feedforward" and {r["cylinder"] for r in metrics["rows"]} == set(range(1, 7))
    assert (out / "ca50.png").stat().st_size > 1000
    emulator = json.loads((out / "emulator.json").read_text())
    assert emulator["commands_rejected"] == {}
    assert emulator["commands_accepted"] > 0


def test_combustion_frames_on_vcan0_follow_firing_order_and_cycle_stamping(tmp_path: Path) -> None:
    log = tmp_path / "bus.asc"
    proc = subprocess.run(
        [sys.executable, "-m", "emulator", "--scenario", str(ROOT / "scenarios" / "case1.yaml"),
         "--mode", "lockstep", "--duration", "1", "--log", str(log), "--engine", str(tmp_path / "e.yaml"),
         "--interface", "socketcan", "--channel", "vcan0"],
        capture_output=True, text=True, timeout=300,
        cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2 and "e.yaml: no such engine file" in proc.stderr  # input checked first
    proc = subprocess.run(
        [sys.executable, "-m", "emulator", "--scenario", str(ROOT / "scenarios" / "case1.yaml"),
         "--mode", "realtime", "--duration", "1", "--log", str(log),
         "--interface", "socketcan", "--channel", "vcan0"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    codec = Codec.default()
    events = [
        codec.decode(m).signals
        for m in can.LogReader(str(log))
        if codec.name_of(m.arbitration_id) == "COMBUSTION"
    ]
    assert len(events) >= 6 * 9
    assert [int(e["Cylinder"]) for e in events[:12]] == list(FIRING) * 2
    assert [int(e["Cycle"]) for e in events[:12]] == [1] * 6 + [2] * 6
