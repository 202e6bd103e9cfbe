"""The hub killed and restarted under both running nodes (real processes, realtime): both notice
the end of the stream, reconnect with backoff, and the engine is commanded again within 6 cycles
of the hub's return (the reconnect backoff's cap, 0.2 s = 2 cycles at 1200 rpm, plus the 3 cycles a
restart may cost, plus one for the frames the hub holds for a client that joins); neither spins
while it is down."""

from __future__ import annotations

import json
import time
from pathlib import Path

from bench.nodes import NodeProcess
from bench.run import bus_args
from bench.soak import HubProcess, _combustion_tx, _cycle_at, recovery_cycles, sim_time

REPO = Path(__file__).resolve().parents[1]
SCENARIO = str(REPO / "scenarios" / "case1.yaml")
HUB_DOWN_S = 1.0
RESUME_CYCLES = 6


def _cpu_s(node: NodeProcess) -> float:
    fields = Path(f"/proc/{node.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0  # utime + stime, clock ticks of 10 ms


def test_both_nodes_resume_after_the_hub_is_killed_and_restarted(tmp_path: Path) -> None:
    hub = HubProcess()
    elog, esum, csum = tmp_path / "engine.blf", tmp_path / "engine.json", tmp_path / "controller.json"
    controller = NodeProcess("controller", ["--summary", str(csum), *bus_args(hub.config)])
    try:
        controller.wait_for("ready")
        reports: list[tuple[float, float]] = []
        args = ["--scenario", SCENARIO, "--mode", "realtime", "--duration", "7", "--log", str(elog),
                "--summary", str(esum), *bus_args(hub.config)]  # fmt: skip
        emulator = NodeProcess("emulator", args, on_progress=lambda t, _: reports.append((time.time(), t)))
        try:
            emulator.wait_for("ready")
            ready = time.time()
            while emulator.wait_for("progress", timeout_s=60)["t_s"] < 2.0:
                pass
            hub.kill()
            cpu0 = _cpu_s(controller)
            time.sleep(HUB_DOWN_S)
            cpu_down = _cpu_s(controller) - cpu0
            hub.start()
            up = time.time()
            emulator.wait_for("done", timeout_s=60)
        finally:
            code = emulator.stop()
        assert code == 0, emulator.stderr_lines[-5:]
    finally:
        ccode = controller.stop()
        hub.stop()
    assert ccode == 0, controller.stderr_lines[-5:]
    assert cpu_down < 0.5 * HUB_DOWN_S, f"controller used {cpu_down:.2f} s of CPU in {HUB_DOWN_S} s down"
    engine, ctl = json.loads(esum.read_text()), json.loads(csum.read_text())
    assert engine["transport"]["reopens"] >= 1 and ctl["transport"]["reopens"] >= 1, (engine, ctl)
    rows = _combustion_tx(elog)
    back_at = _cycle_at(rows, sim_time(reports, up, ready))
    assert back_at is not None
    cycles = recovery_cycles(rows, back_at)
    assert cycles is not None and cycles <= RESUME_CYCLES, (back_at, cycles)
