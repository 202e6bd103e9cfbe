"""Emulator test helpers: a fake clock, an in-memory bus and a scripted SOI commander.

The fake bus has the surface :class:`emulator.node.EngineNode` uses of
:class:`transport.ResilientBus` (``send``, ``recv`` and the fault counters). ``recv`` with an
empty inbox advances the fake clock by its timeout, so realtime waits and lockstep command waits
cost no wall time.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Callable, Iterable
from typing import Any

import can
import pytest

from dbc import Codec
from emulator.config import load_engine_file
from emulator.ecu import EcuConfig
from emulator.faults import FaultInjector
from emulator.node import EngineNode, SimMode
from emulator.plant import Engine, EngineConfig
from emulator.scenario import Scenario, parse_scenario

CONTROLLER_ADDRESS = 0x27


class FakeClock:
    """A monotonic clock in seconds that only moves when told to."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def advance(self, dt_s: float) -> None:
        self.now += dt_s


Responder = Callable[[can.Message], Iterable[can.Message] | None]


class FakeBus:
    """In-memory bus: records every frame sent, hands queued frames to ``recv``.

    :param responder: called with every frame sent; the frames it returns are queued for ``recv``
        (a peer node answering on the bus).
    """

    def __init__(self, clock: FakeClock | None = None, responder: Responder | None = None) -> None:
        self.clock = clock
        self.responder = responder
        self.sent: list[can.Message] = []
        self.inbox: collections.deque[can.Message] = collections.deque()
        self.send_errors = 0
        self.recv_errors = 0
        self.reopens = 0
        self.last_error = ""

    def send(self, msg: can.Message) -> bool:
        self.sent.append(msg)
        if self.responder is not None:
            self.inbox.extend(self.responder(msg) or ())
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self.inbox:
            return self.inbox.popleft()
        if self.clock is not None and timeout:
            self.clock.advance(timeout)
        return None


class Recorder(can.Listener):
    """Keeps every frame the node logs (sent and received), stamped with simulated time."""

    def __init__(self) -> None:
        self.messages: list[can.Message] = []

    def on_message_received(self, msg: can.Message) -> None:
        self.messages.append(msg)


class Commander:
    """A scripted controller: answers COMBUSTION (cylinder c, cycle k) with SOI_CMD for cycle k + 1.

    :param soi: ``(cylinder, cycle) -> SOI in CAD aTDC``, or ``None`` to send nothing for it.
    """

    def __init__(self, codec: Codec, soi: Callable[[int, int], float | None] | None = None) -> None:
        self.codec = codec
        self.soi = soi or (lambda cylinder, cycle: -8.0)
        self.sent: list[can.Message] = []

    def __call__(self, msg: can.Message) -> list[can.Message]:
        if self.codec.name_of(msg.arbitration_id) != "COMBUSTION":
            return []
        signals = self.codec.decode(msg).signals
        cylinder, cycle = int(signals["Cylinder"]), int(signals["Cycle"]) + 1
        if cycle < 3:
            return []
        soi = self.soi(cylinder, cycle)
        if soi is None:
            return []
        cmd = self.codec.encode(
            "SOI_CMD",
            {"Cylinder": cylinder, "Cycle": cycle % 65536, "SOI": soi, "Mode": 1},
            source_address=CONTROLLER_ADDRESS,
        )
        self.sent.append(cmd)
        return [cmd]


def make_scenario(duration_s: float = 2.0, speed_rpm: float = 1200.0, **first: float) -> Scenario:
    point = {
        "t": 0,
        "speed_rpm": speed_rpm,
        "charge_temp_K": 300,
        "boost_bar": 1.5,
        "phi": 0.7,
        "egr": 0.25,
        "ca50_ref": 8,
        **first,
    }
    return parse_scenario({"name": "test", "duration_s": duration_s, "setpoints": [point]}, "test.yaml")


@dataclasses.dataclass
class Run:
    node: EngineNode
    summary: dict[str, Any]
    log: list[can.Message]
    codec: Codec

    def decoded(self, name: str, *, rx: bool = False) -> list[tuple[float, dict[str, float]]]:
        """(simulated time s, signals) of every frame ``name`` the node sent (or received)."""
        out = []
        for msg in self.log:
            if msg.is_rx == rx and self.codec.name_of(msg.arbitration_id) == name:
                out.append((msg.timestamp, self.codec.decode(msg).signals))
        return out

    def combustion(self, cylinder: int | None = None) -> list[dict[str, float]]:
        rows = [s for _, s in self.decoded("COMBUSTION")]
        return [s for s in rows if cylinder is None or int(s["Cylinder"]) == cylinder]


@pytest.fixture(name="Commander")
def commander_class() -> type[Commander]:
    """The scripted-controller class (for tests that build their own responder)."""
    return Commander


@pytest.fixture(name="make_scenario")
def make_scenario_fixture() -> Callable[..., Scenario]:
    """``make_scenario(duration_s, speed_rpm, **first_setpoint_overrides)``: a one-setpoint scenario."""
    return make_scenario


@pytest.fixture
def run_engine() -> Callable[..., Run]:
    """Run an :class:`EngineNode` on a fake bus and fake clock; returns a :class:`Run`."""

    def run(
        *,
        scenario: Scenario | None = None,
        ecu: EcuConfig | None = None,
        responder: Responder | None = None,
        commander_soi: Callable[[int, int], float | None] | None = None,
        mode: SimMode = SimMode.LOCKSTEP,
        duration_s: float | None = None,
        seed: int = 0,
        faults: FaultInjector | None = None,
        plant: EngineConfig | None = None,
    ) -> Run:
        codec = Codec()  # fresh alive counters per run
        shipped_plant, shipped_ecu = load_engine_file()
        plant = plant or shipped_plant
        clock = FakeClock()
        if responder is None:
            responder = Commander(codec, commander_soi)
        bus = FakeBus(clock, responder)
        recorder = Recorder()
        node = EngineNode(
            bus,
            codec,
            Engine(plant, seed=seed),
            scenario or make_scenario(),
            ecu or shipped_ecu,
            mode=mode,
            duration_s=duration_s,
            listener=recorder,
            clock=clock,
            faults=faults,
        )
        summary = node.run()
        return Run(node, summary, recorder.messages, codec)

    return run
