"""End to end on vcan0: emulator and controller as two processes, recorded, scored (``hil run``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import can

from dbc import Codec
from emulator.frames import CYCLIC_MESSAGES

ROOT = Path(__file__).resolve().parents[2]
FIRING = (1, 5, 3, 6, 2, 4)


def test_hil_run_over_vcan0_records_scores_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "bench.cli", "run", str(ROOT / "scenarios" / "case2.yaml"),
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


def _combustion(log: Path) -> list[tuple[int, int, float, float]]:
    codec = Codec.default()
    out = []
    for msg in can.LogReader(str(log)):
        if codec.name_of(msg.arbitration_id) == "COMBUSTION" and not msg.is_rx:
            s = codec.decode(msg).signals
            out.append((int(s["Cylinder"]), int(s["Cycle"]), round(s["CA50"], 2), round(s["SOI"], 2)))
    return out


def test_cyclic_frames_on_vcan0_keep_their_dbc_periods(tmp_path: Path) -> None:
    log = tmp_path / "bus.blf"
    proc = subprocess.run(
        [sys.executable, "-m", "emulator", "--scenario", str(ROOT / "scenarios" / "case1.yaml"),
         "--mode", "lockstep", "--duration", "1.2", "--log", str(log),
         "--interface", "socketcan", "--channel", "vcan0"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    codec = Codec.default()
    stamps: dict[str, list[float]] = {}
    for msg in can.LogReader(str(log)):
        name = codec.name_of(msg.arbitration_id)
        if name in CYCLIC_MESSAGES and not msg.is_rx:  # the scheduler's (DM1 is the J1939 services')
            stamps.setdefault(name, []).append(msg.timestamp)
    for name, times in stamps.items():
        period = codec.spec(name).cycle_time_s
        gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
        assert gaps and all(abs(g - period) < 1e-6 for g in gaps), name


def test_two_lockstep_runs_on_vcan0_with_the_same_seed_give_identical_combustion(tmp_path: Path) -> None:
    logs = []
    for run in ("a", "b"):
        out = tmp_path / run
        proc = subprocess.run(
            [sys.executable, "-m", "bench.cli", "run", str(ROOT / "scenarios" / "case1.yaml"),
             "--law", "adaptive", "--duration", "1.5", "--seed", "3", "--out", str(out),
             "--interface", "socketcan", "--channel", "vcan0"],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        logs.append(_combustion(out / "bus.blf"))
    assert len(logs[0]) >= 6 * 12
    assert logs[0] == logs[1]
