"""Spoofed SOI commands and killed processes, over the embedded hub with the real processes.

* A third participant sends well-formed SOI_CMD frames with a wrong source address, a replayed real
  frame, a stale (repeated) counter and a bad CRC: none is applied, all are counted by reason. Every
  forged frame is acknowledged before the next: a witness on the bus must have received it (the hub
  forwards each frame to every client at once, so the engine has it too), which makes the counts
  exact; the test runs :data:`SPOOF_REPEATS` times in a row, against one long-running controller
  (that also sees 20 engine restarts).
* The controller killed mid-run: the engine falls back to its base map within its timeout and the
  lockstep run completes. The emulator killed: the controller reports the silent engine and stops
  commanding.

Readiness, progress and the end of a run come from the nodes' status channel (``--status-fd``).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest
import yaml

from bench.nodes import NodeProcess
from bench.run import bus_args
from dbc import Codec
from dbc.e2e import counter_of, profile2_crc, protect
from emulator.config import load_engine_file
from emulator.frames import BASE_MAP_TIMEOUT, COMMANDED, HELD_LAST_VALID
from transport import open_bus
from transport.hub import Hub

REPO = Path(__file__).resolve().parents[1]
SCENARIO = str(REPO / "scenarios" / "case1.yaml")
SPOOF_SOI = 4.75  #: inside the engine's window (-20, 5), outside the controller's (-12, 2)
WRONG_SA = 0x33
DURATION_S = 5.0  #: the realtime run of the spoofing test; the spoofer is done after about 3 s
SPOOF_REPEATS = 20  #: the spoofing test runs this many times in a row (it must pass every time)
ACK_TIMEOUT_S = 2.0  #: how long the spoofer waits for the witness to see its forged frame


def _stderr(node: NodeProcess) -> str:
    return "\n".join(node.stderr_lines)


def _read_log(path: Path, codec: Codec) -> list[tuple[float, bool, str, dict]]:
    out = []
    with can.LogReader(str(path)) as reader:
        for msg in reader:
            name = codec.name_of(msg.arbitration_id) if msg.is_extended_id else None
            if name in ("COMBUSTION", "SOI_CMD", "ENGINE_STATUS"):
                out.append((msg.timestamp, msg.is_rx, name, codec.decode(msg).signals))
    return out


class Spoofer(threading.Thread):
    """A third bus participant: watches the real SOI_CMD stream and injects forged frames."""

    def __init__(self, hub_config: dict, rounds: int = 3, period_s: float = 0.2) -> None:
        super().__init__(daemon=True)
        self.hub_config = hub_config
        self.rounds = rounds
        self.period_s = period_s
        self.codec = Codec()
        self.spec = self.codec.spec("SOI_CMD")
        self.sent: dict[str, int] = {"source_address": 0, "replay": 0, "stale_counter": 0, "crc": 0}
        self.error: BaseException | None = None

    def _forge(self, real: can.Message, counter: int, *, good_crc: bool) -> can.Message:
        signals = self.codec.decode(real).signals
        msg = self.codec.encode(
            "SOI_CMD",
            {
                "Cylinder": signals["Cylinder"],
                "Cycle": (int(signals["Cycle"]) + 1) % 65536,
                "SOI": SPOOF_SOI,
                "Mode": 1,
            },
            source_address=0x27,
        )
        payload = protect(bytearray(msg.data), self.spec.e2e_data_id, counter)
        if not good_crc:
            payload[0] ^= 0x5A
        msg.data = payload
        return msg

    def run(self) -> None:
        try:
            self._run()
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.error = exc

    def _run(self) -> None:
        history: list[tuple[float, can.Message]] = []
        with open_bus(self.hub_config) as bus, open_bus(self.hub_config) as witness:

            def send_acknowledged(spoof: can.Message) -> None:
                """Send, then wait until the witness has the frame: the hub forwarded it to everyone."""
                while witness.recv(0.0) is not None:  # what came before (e.g. the replayed frame's original)
                    pass
                bus.send(spoof)
                deadline = time.monotonic() + ACK_TIMEOUT_S
                while time.monotonic() < deadline:
                    got = witness.recv(0.05)
                    if got is not None and (got.arbitration_id, bytes(got.data)) == (
                        spoof.arbitration_id, bytes(spoof.data),
                    ):  # fmt: skip
                        return
                raise AssertionError(f"forged frame 0x{spoof.arbitration_id:X} not forwarded")

            def watch(until: float) -> None:
                while time.monotonic() < until:
                    msg = bus.recv(0.01)
                    if msg is not None and self.codec.name_of(msg.arbitration_id) == "SOI_CMD":
                        history.append((time.monotonic(), msg))

            deadline = time.monotonic() + 30
            while len(history) < 24 and time.monotonic() < deadline:
                watch(time.monotonic() + 0.05)
            assert history, "no real SOI_CMD seen"
            for _ in range(self.rounds):
                for kind in self.sent:
                    watch(time.monotonic() + self.period_s)
                    latest = history[-1][1]
                    if kind == "source_address":
                        real = self.codec.decode(latest).signals
                        spoof = self.codec.encode(
                            "SOI_CMD",
                            {
                                "Cylinder": real["Cylinder"],
                                "Cycle": (int(real["Cycle"]) + 1) % 65536,
                                "SOI": SPOOF_SOI,
                                "Mode": 1,
                            },
                            source_address=WRONG_SA,
                        )
                    elif kind == "replay":  # a real frame of ~0.2 s ago, resent unchanged
                        old = next(m for t, m in reversed(history) if t < time.monotonic() - 0.15)
                        spoof = can.Message(
                            arbitration_id=old.arbitration_id, data=bytes(old.data), is_extended_id=True
                        )
                    elif kind == "stale_counter":  # the counter the engine just accepted, valid CRC
                        spoof = self._forge(latest, counter_of(latest.data), good_crc=True)
                    else:  # the next counter, but a wrong CRC
                        spoof = self._forge(latest, (counter_of(latest.data) + 1) % 16, good_crc=False)
                        assert profile2_crc(spoof.data, self.spec.e2e_data_id) != spoof.data[0]
                    send_acknowledged(spoof)
                    self.sent[kind] += 1


@pytest.fixture(scope="module")
def spoof_bus() -> Iterator[dict]:
    """One hub and one controller for every repetition of the spoofing test (a long-running
    controller that sees each new engine run as an engine restart)."""
    with Hub(port=0) as hub:
        config = {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": hub.port}
        controller = NodeProcess("controller", bus_args(config))
        try:
            controller.wait_for("ready")
            yield config
        finally:
            controller.stop()


@pytest.mark.parametrize("repeat", range(SPOOF_REPEATS))
def test_spoofed_soi_commands_are_never_applied_and_are_counted_by_reason(
    spoof_bus: dict, tmp_path: Path, repeat: int
) -> None:
    hub_config = spoof_bus
    log, summary = tmp_path / "engine.log", tmp_path / "engine.json"
    spoofer = Spoofer(hub_config)  # it starts forging once it has seen the real command stream
    spoofer.start()
    sim_t: list[float] = []  # the engine's progress reports (simulated s)
    emulator = NodeProcess(
        "emulator",
        ["--scenario", SCENARIO, "--mode", "realtime", "--duration", str(DURATION_S)]
        + ["--log", str(log), "--summary", str(summary), *bus_args(hub_config)],
        on_progress=lambda t_s, _: sim_t.append(t_s),
    )
    try:
        emulator.wait_for("ready")
        spoofer.join(30)
        # every forged frame went out while the engine was still reading the bus
        assert emulator.alive() and sim_t[-1] < DURATION_S, f"the run ended first: {sim_t}"
        emulator.wait_for("done", timeout_s=90)
    finally:
        code = emulator.stop()
    assert code == 0, _stderr(emulator)
    assert spoofer.error is None, spoofer.error
    assert not spoofer.is_alive()
    sent = spoofer.sent
    assert all(n == 3 for n in sent.values()), sent
    result = json.loads(summary.read_text())
    rejected = result["commands_rejected"]
    assert rejected.get("source_address", 0) == sent["source_address"], rejected
    assert rejected.get("crc", 0) == sent["crc"], rejected
    stale = sum(rejected.get(r, 0) for r in ("counter_repeat", "counter_jump", "cycle_past"))
    assert stale >= sent["replay"] + sent["stale_counter"], rejected
    assert set(rejected) <= {
        "source_address",
        "crc",
        "counter_repeat",
        "counter_jump",
        "cycle_past",
        "hysteresis",
    }
    rows = _read_log(log, Codec())
    applied = [
        s["SOI"] for _, rx, n, s in rows if n == "COMBUSTION" and not rx and s["SoiSource"] == COMMANDED
    ]
    assert len(applied) > 100
    assert SPOOF_SOI not in [round(v, 2) for v in applied]
    assert max(applied) <= 2.0 + 0.01  # never above the controller's window: no forged command got in
    spoofs_on_bus = [s for _, rx, n, s in rows if n == "SOI_CMD" and rx and round(s["SOI"], 2) == SPOOF_SOI]
    assert len(spoofs_on_bus) >= sent["source_address"] + sent["stale_counter"] + sent["crc"]


def _engine_file(tmp_path: Path, wait_s: float) -> Path:
    """The shipped engine file with a short lockstep wait (the kill test's stall is 18 waits)."""
    plant_path = REPO / "engines" / "maxxforce13.yaml"
    data = yaml.safe_load(plant_path.read_text(encoding="utf-8"))
    data.setdefault("ecu", {})
    data["ecu"] = {**(data["ecu"] or {}), "lockstep_wait_s": wait_s}
    path = tmp_path / "engine.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_controller_killed_engine_falls_back_within_its_timeout_and_the_lockstep_run_completes(
    hub_config: dict, tmp_path: Path
) -> None:
    log, summary = tmp_path / "engine.log", tmp_path / "engine.json"
    engine_file = _engine_file(tmp_path, 0.05)
    _, ecu = load_engine_file(engine_file)
    controller = NodeProcess("controller", bus_args(hub_config))
    try:
        controller.wait_for("ready")
        emulator = NodeProcess(
            "emulator",
            ["--scenario", SCENARIO, "--engine", str(engine_file), "--mode", "lockstep", "--duration", "6"]
            + ["--log", str(log), "--summary", str(summary), *bus_args(hub_config)],
        )
        try:
            while emulator.wait_for("progress", timeout_s=60)["t_s"] < 2.0:
                pass
            controller.proc.kill()  # SIGKILL: no goodbye on the bus
            controller.proc.wait(10)
            emulator.wait_for("done", timeout_s=120)
        finally:
            code = emulator.stop()
        assert code == 0, _stderr(emulator)
    finally:
        controller.stop()
    result = json.loads(summary.read_text())
    assert result["sim_time_s"] >= 5.99 and not result["stopped_early"]
    assert result["base_map_cylinders"] == [1, 2, 3, 4, 5, 6]
    rows = [(s, t) for t, rx, n, s in _read_log(log, Codec()) if n == "COMBUSTION" and not rx]
    timeout = ecu.cmd_timeout_cycles
    for cylinder in range(1, 7):
        seq = [(int(s["Cycle"]), int(s["SoiSource"])) for s, _ in rows if int(s["Cylinder"]) == cylinder]
        last_cmd = max(c for c, src in seq if src == COMMANDED)
        after = [src for c, src in seq if c > last_cmd]
        assert after[: timeout - 1] == [HELD_LAST_VALID] * (timeout - 1), (cylinder, after[:6])
        first_base = next(c for c, src in seq if c > last_cmd and src == BASE_MAP_TIMEOUT)
        assert first_base - last_cmd <= timeout + 1
        assert set(after[timeout - 1 :]) == {BASE_MAP_TIMEOUT}
        assert seq[-1][0] >= 55  # the run went on to the end (6 s at 1200 rpm = 60 cycles)
    masks = [int(s["BaseMapFallbackMask"]) for t, rx, n, s in _read_log(log, Codec()) if n == "ENGINE_STATUS"]
    assert masks[-1] == 0x3F


def test_emulator_killed_controller_reports_the_silent_engine_and_stops_commanding(
    hub_config: dict, tmp_path: Path
) -> None:
    log, summary = tmp_path / "controller.log", tmp_path / "controller.json"
    controller = NodeProcess(
        "controller", ["--log", str(log), "--summary", str(summary)] + bus_args(hub_config)
    )
    try:
        controller.wait_for("ready")
        emulator = NodeProcess(
            "emulator",
            ["--scenario", SCENARIO, "--mode", "realtime", "--duration", "30"] + bus_args(hub_config),
        )
        try:
            emulator.wait_for("ready")
            time.sleep(3.0)
        finally:
            emulator.proc.kill()
            killed_at = time.time()
            emulator.stop()
        time.sleep(2.0)  # > ENGINE_SILENT_S
    finally:
        code = controller.stop()
    assert code == 0, _stderr(controller)
    result = json.loads(summary.read_text())
    assert result["engine_silent_events"] >= 1
    assert result["engine_silent_now"] is True
    commands = [t for t, _, n, _ in _read_log(log, Codec()) if n == "SOI_CMD"]  # only the controller sends it
    assert len(commands) > 50
    assert max(commands) < killed_at + 0.05
