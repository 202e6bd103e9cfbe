"""Bus-level faults on a real SocketCAN vcan0: a cangen flood during a lockstep ``hil run``, spoofed
SOI commands from cansend, and the interface going down and up during a realtime run (readiness,
progress and the end of the nodes' runs from their status channel, ``--status-fd``)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from bench.buslog import relative_time
from bench.nodes import NodeProcess
from dbc import Codec
from dbc.e2e import counter_of, protect

CHANNEL = "vcan0"
REPO = Path(__file__).resolve().parents[2]
BUS = ["--interface", "socketcan", "--channel", CHANNEL]
BUS_FRAMES = Path(f"/sys/class/net/{CHANNEL}/statistics/tx_packets")  #: frames vcan0 carried
OWN_IDS = ("0CFF2000", "0CEF0027", "18FF40F9")  # COMBUSTION, SOI_CMD, BENCH_CMD
SPOOF_SOI = 4.75
CASE1 = str(REPO / "scenarios" / "case1.yaml")
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}

needs_can_utils = pytest.mark.skipif(
    shutil.which("cangen") is None or shutil.which("cansend") is None, reason="can-utils not installed"
)


def _frames(
    path: Path, codec: Codec, names: set[str], relative: bool = False
) -> list[tuple[float, bool, str, dict]]:
    """(timestamp s, is_rx, name, signals) of the named messages (``relative``: s since the first frame)."""
    out = []
    with can.LogReader(str(path)) as reader:
        for msg in relative_time(reader) if relative else reader:
            name = (
                codec.name_of(msg.arbitration_id) if msg.is_extended_id and not msg.is_error_frame else None
            )
            if name in names and len(msg.data) == 8:
                out.append((msg.timestamp, msg.is_rx, name, codec.decode(msg).signals))
    return out


def _stderr(node: NodeProcess) -> str:
    return "\n".join(node.stderr_lines)


def _assert_applied_soi_in_window(log: Path, codec: Codec) -> list[dict]:
    from emulator.ecu import EcuConfig

    lo, hi = EcuConfig().soi_window_cad
    rows = [s for _, rx, n, s in _frames(log, codec, {"COMBUSTION"}) if not rx]
    applied = [s["SOI"] for s in rows if int(s["SoiSource"]) == 0]
    assert applied and all(lo <= v <= hi for v in applied)
    assert SPOOF_SOI not in {round(v, 2) for v in applied}
    return rows


@needs_can_utils
def test_cangen_flood_during_a_lockstep_run(tmp_path: Path) -> None:
    """Random IDs/DLCs/payloads plus random payloads on our own IDs, during `hil run`."""
    frames_before = int(BUS_FRAMES.read_text())
    floods = [subprocess.Popen(["cangen", CHANNEL, "-g", "2", "-e", "-I", "r", "-L", "r", "-D", "r"])]
    floods += [
        subprocess.Popen(["cangen", CHANNEL, "-g", "40", "-e", "-I", can_id, "-L", "r", "-D", "r"])
        for can_id in OWN_IDS
    ]
    out = tmp_path / "run"
    try:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "bench.cli",
                "run",
                "scenarios/case2.yaml",
                "--law",
                "feedforward",
                "--duration",
                "3",
                "--out",
                str(out),
                *BUS,
            ],
            cwd=REPO,
            env=ENV,
            capture_output=True,
            text=True,
            timeout=150,
        )
    finally:
        for flood in floods:
            flood.terminate()
            flood.wait(10)
    assert proc.returncode == 0, proc.stderr[-3000:]
    emulator = json.loads((out / "emulator.json").read_text())
    controller = json.loads((out / "controller.json").read_text())
    # the engine: the random-id flood kept out by its acceptance filter (only ids that hit a DBC
    # parameter group pass), every rejected SOI_CMD counted, only window-valid SOIs applied
    carried = int(BUS_FRAMES.read_text()) - frames_before
    assert carried > 1000 and emulator["foreign_frames"] < 0.05 * carried, (
        carried,
        emulator["foreign_frames"],
    )
    rejected = emulator["commands_rejected"]
    assert sum(rejected.values()) > 5, rejected
    assert set(rejected) <= {
        "source_address",
        "decode",
        "crc",
        "counter_repeat",
        "counter_jump",
        "hysteresis",
        "cylinder",
        "cycle_past",
        "cycle_ahead",
    }
    assert emulator["commands_accepted"] > 100
    codec = Codec()
    rows = _assert_applied_soi_in_window(out / "bus.blf", codec)
    assert {int(s["Cylinder"]) for s in rows} == set(range(1, 7))
    # the controller: E2E rejections and ignored frames counted
    assert sum(v for k, v in controller["e2e_rejected"].items() if k.startswith("COMBUSTION.")) > 5
    assert sum(controller["frames_ignored"].values()) > 100
    metrics = json.loads((out / "metrics.json").read_text())
    assert {r["cylinder"] for r in metrics["rows"]} == set(range(1, 7))
    # what the flood lets through is the law's own command: every SOI the engine applied from a command
    # equals, cylinder and cycle for cycle, the feedforward command of the same run without a flood (both
    # nodes in one process, no bus); frames the flood spoiled leave the engine holding or on its base map,
    # but most cycles stay commanded
    from bench.run import run_scenario
    from emulator.frames import COMMANDED

    ref = run_scenario(REPO / "scenarios" / "case2.yaml", "feedforward", tmp_path / "ref", in_process=True,
                       duration_s=3.0)  # fmt: skip

    def applied(log: Path) -> dict[tuple[int, int], tuple[int, float]]:
        """(cylinder, cycle) -> (SoiSource, applied SOI) of the engine's own COMBUSTION frames."""
        rows = _frames(log, codec, {"COMBUSTION"})
        return {(int(s["Cylinder"]), int(s["Cycle"])): (int(s["SoiSource"]), s["SOI"]) for _, rx, _, s in rows
                if not rx}  # fmt: skip

    flooded, clean = applied(out / "bus.blf"), applied(ref.log)
    commanded = {k: soi for k, (src, soi) in flooded.items() if src == COMMANDED and k in clean}
    assert len(commanded) >= 0.5 * len(flooded), (len(commanded), len(flooded))
    differ = [k for k, soi in commanded.items() if clean[k][0] != COMMANDED or abs(soi - clean[k][1]) > 0.05]
    # A flood may change a command without any node failing: E2E profile 2's CRC-8 takes 1 in 256 random
    # payloads (a forged BENCH_CMD changes the reference for up to 100 ms, a forged SOI_CMD one
    # injection), and a receiver whose socket queue the flood overruns loses a sensor frame, which moves
    # the feedforward command where the inputs move fast (seen: cycles 4-6 of the start-up, with no
    # forgery in the log). Safety is asserted above (every applied SOI in the window, no spoofed value);
    # here: most commanded cycles are the law's own.
    forged = _forged_frames_passing_crc(out / "bus.blf", codec)
    assert len(differ) <= 0.25 * len(commanded), (len(differ), len(commanded), differ[:5], forged)


def _forged_frames_passing_crc(log: Path, codec: Codec) -> int:
    """Received frames on an E2E-protected id with a valid CRC that the run's own senders cannot have
    sent: BENCH_CMD (only ever sent by the emulator itself, so every received one is foreign), and
    SOI_CMD beyond the controller's count of its own commands."""
    from dbc.e2e import profile2_crc

    bench_id = codec.spec("BENCH_CMD").e2e_data_id
    soi_id = codec.spec("SOI_CMD").e2e_data_id
    bench = soi = 0
    with can.LogReader(str(log)) as reader:
        for msg in reader:
            ours = msg.is_extended_id and not msg.is_error_frame
            name = codec.name_of(msg.arbitration_id) if ours else None
            if not msg.is_rx or len(msg.data) != 8 or name not in ("BENCH_CMD", "SOI_CMD"):
                continue
            data_id = bench_id if name == "BENCH_CMD" else soi_id
            if msg.data[0] == profile2_crc(bytes(msg.data), data_id):
                bench += name == "BENCH_CMD"
                soi += name == "SOI_CMD"
    controller_sent = json.loads((log.parent / "controller.json").read_text())["commands_by_mode"]
    return bench + max(0, soi - sum(controller_sent.values()))


@needs_can_utils
def test_spoofed_soi_commands_from_cansend_are_not_applied_and_counted(tmp_path: Path) -> None:
    log, summary = tmp_path / "engine.log", tmp_path / "engine.json"
    codec = Codec()
    spec = codec.spec("SOI_CMD")
    controller = NodeProcess("controller", BUS)
    try:
        controller.wait_for("ready")
        with can.Bus(interface="socketcan", channel=CHANNEL) as watch:
            emulator = NodeProcess(
                "emulator",
                ["--scenario", CASE1, "--mode", "realtime", "--duration", "4"]
                + ["--log", str(log), "--summary", str(summary), *BUS],
            )
            real: list[can.Message] = []
            deadline = time.monotonic() + 120
            while len(real) < 30 and time.monotonic() < deadline:
                msg = watch.recv(0.5)
                if msg is not None and codec.name_of(msg.arbitration_id) == "SOI_CMD":
                    real.append(msg)
            assert len(real) >= 30, "no SOI_CMD stream"
            replay = real[-20]
            latest = real[-1]
            sig = codec.decode(latest).signals
            forged = codec.encode(
                "SOI_CMD",
                {
                    "Cylinder": sig["Cylinder"],
                    "Cycle": (int(sig["Cycle"]) + 1) % 65536,
                    "SOI": SPOOF_SOI,
                    "Mode": 1,
                },
                source_address=0x27,
            )
            bad_crc = protect(bytearray(forged.data), spec.e2e_data_id, (counter_of(latest.data) + 1) % 16)
            bad_crc[0] ^= 0x5A
            frames = {
                "source_address": ("0CEF0033", bytes(protect(bytearray(forged.data), spec.e2e_data_id, 0))),
                "crc": ("0CEF0027", bytes(bad_crc)),
                "replay": ("0CEF0027", bytes(replay.data)),
            }
            for can_id, data in frames.values():
                subprocess.run(["cansend", CHANNEL, f"{can_id}#{data.hex().upper()}"], check=True, timeout=30)
                time.sleep(0.1)
        try:
            emulator.wait_for("done", timeout_s=120)
        finally:
            code = emulator.stop()
        assert code == 0, _stderr(emulator)
    finally:
        controller.stop()
    rejected = json.loads(summary.read_text())["commands_rejected"]
    assert rejected.get("source_address", 0) == 1, rejected
    assert rejected.get("crc", 0) == 1, rejected
    assert sum(rejected.get(r, 0) for r in ("counter_repeat", "counter_jump", "cycle_past")) >= 1, rejected
    _assert_applied_soi_in_window(log, codec)


def _ip(*args: str) -> None:
    subprocess.run(["ip", "link", "set", CHANNEL, *args], check=True, timeout=30)


def test_interface_down_and_up_both_processes_survive_and_resume(tmp_path: Path) -> None:
    if os.geteuid() != 0:
        pytest.skip("needs root to take vcan0 down (runs as root under .ci/vcan/with-vcan)")
    elog, esum = tmp_path / "engine.log", tmp_path / "engine.json"
    clog, csum = tmp_path / "controller.log", tmp_path / "controller.json"
    controller = NodeProcess("controller", ["--log", str(clog), "--summary", str(csum), *BUS])
    try:
        controller.wait_for("ready")
        emulator = NodeProcess(
            "emulator",
            ["--scenario", CASE1, "--mode", "realtime", "--duration", "3.5"]
            + ["--log", str(elog), "--summary", str(esum), *BUS],
        )
        try:
            while emulator.wait_for("progress", timeout_s=60)["t_s"] < 1.0:
                pass
            try:
                _ip("down")
                down_at = time.time()
                time.sleep(0.5)
            finally:
                _ip("up")
            up_at = time.time()
            emulator.wait_for("done", timeout_s=120)
        finally:
            code = emulator.stop()
        assert code == 0, _stderr(emulator)
        time.sleep(0.3)
    finally:
        rc = controller.stop()
    assert rc == 0, _stderr(controller)
    emulator_summary = json.loads(esum.read_text())
    assert emulator_summary["transport"]["send_errors"] > 0
    assert not emulator_summary["stopped_early"]
    codec = Codec()
    engine = _frames(elog, codec, {"COMBUSTION", "SOI_CMD"}, relative=True)
    # the engine's log is in simulated time (from the wall clock's start): frames go on to the end of 3.5 s
    assert max(t for t, rx, n, _ in engine if n == "COMBUSTION" and not rx) > 3.0
    assert [t for t, rx, n, _ in engine if n == "SOI_CMD" and rx and t > 3.0]
    ctl = _frames(clog, codec, {"SOI_CMD", "COMBUSTION"})
    assert [t for t, _, n, _ in ctl if n == "SOI_CMD" and t > up_at + 0.2], "controller did not resume"
    assert [t for t, _, n, _ in ctl if n == "COMBUSTION" and t > up_at + 0.2]
    assert not [t for t, _, n, _ in ctl if n == "COMBUSTION" and down_at + 0.05 < t < up_at - 0.05]
    _assert_applied_soi_in_window(elog, codec)
