"""A node restarted under a running peer is picked up again within 3 engine cycles: a long-running
controller and a restarted engine (cycle counter back to 1, with or without a silence first), a
running engine and a restarted controller. Both nodes for real (the engine node on the emulator
tests' fake bus and clock, the controller node answering every frame it sends)."""

from __future__ import annotations

from collections.abc import Callable

import can
import pytest

from controller.model import load_model
from controller.node import ControllerNode
from controller.supervisor import ControllerConfig, LawName
from dbc import Codec
from emulator.config import load_engine_file
from emulator.frames import COMMANDED
from emulator.node import EngineNode, SimMode
from emulator.plant import Engine
from tests.emulator.conftest import FakeBus, FakeClock, Recorder, make_scenario

RESUME_CYCLES = 3  #: the most engine cycles a restart may cost once both nodes are up
FIRST_COMMANDED_CYCLE = 3  #: cycle 1 is unfuelled, cycle 2 the base map


class ControllerOnTheBus:
    """Answers the engine's frames with a real controller node (which one can be swapped)."""

    def __init__(self, clock: Callable[[], float]) -> None:
        self.clock = clock
        self.node: ControllerNode | None = None
        self.start()

    def start(self) -> ControllerNode:
        """A freshly started controller process: its own codec (alive counters from 0), no state."""
        self.out: list[can.Message] = []
        bus = _ListBus(self.out)
        self.node = ControllerNode(bus, Codec(), load_model(), ControllerConfig(), LawName.FEEDFORWARD,
                                   clock=self.clock)  # fmt: skip
        return self.node

    def __call__(self, msg: can.Message) -> list[can.Message]:
        if self.node is None:  # the controller is down
            return []
        rx = can.Message(arbitration_id=msg.arbitration_id, data=bytes(msg.data), is_extended_id=True)
        self.node.on_frame(rx)
        out, self.out[:] = list(self.out), []
        return out


class _ListBus:
    def __init__(self, out: list[can.Message]) -> None:
        self.out = out

    def send(self, msg: can.Message) -> bool:
        self.out.append(msg)
        return True

    def recv(self, timeout: float | None = None) -> None:
        return None


def _engine_run(responder, duration_s: float, clock: FakeClock | None = None) -> list[dict]:
    """One engine process's run (fresh codec and plant, lockstep): its COMBUSTION frames' signals."""
    codec = Codec()
    plant, ecu = load_engine_file()
    clock = clock or FakeClock()
    recorder = Recorder()
    node = EngineNode(FakeBus(clock, responder), codec, Engine(plant, seed=0), make_scenario(duration_s), ecu,
                      mode=SimMode.LOCKSTEP, listener=recorder, clock=clock)  # fmt: skip
    node.run()
    return [
        codec.decode(m).signals
        for m in recorder.messages
        if not m.is_rx and codec.name_of(m.arbitration_id) == "COMBUSTION"
    ]


def _first_commanded_cycle(rows: list[dict], after_cycle: int = 0) -> dict[int, int]:
    """Per cylinder, the first cycle after ``after_cycle`` whose applied SOI was commanded."""
    out: dict[int, int] = {}
    for s in rows:
        cylinder, cycle = int(s["Cylinder"]), int(s["Cycle"])
        if cycle > after_cycle and int(s["SoiSource"]) == COMMANDED:
            out.setdefault(cylinder, cycle)
    return out


@pytest.mark.parametrize("silence_s", [0.0, 2.0])
def test_a_long_running_controller_commands_a_restarted_engine_within_3_cycles(silence_s: float) -> None:
    wall = FakeClock()
    controller = ControllerOnTheBus(wall)
    first = _engine_run(controller, 4.0)
    assert _first_commanded_cycle(first) == {c: FIRST_COMMANDED_CYCLE for c in range(1, 7)}
    wall.advance(
        silence_s
    )  # the engine process restarts (after a silence the controller notices, or at once)
    second = _engine_run(controller, 2.0)
    commanded = _first_commanded_cycle(second)
    assert set(commanded) == set(range(1, 7)), commanded
    assert max(commanded.values()) <= FIRST_COMMANDED_CYCLE + RESUME_CYCLES, commanded
    # and from then on every injection is commanded, as in the first run
    late = [int(s["SoiSource"]) for s in second if int(s["Cycle"]) > FIRST_COMMANDED_CYCLE + RESUME_CYCLES]
    assert late and set(late) == {COMMANDED}
    assert controller.node is not None and controller.node.summary(1.0)["engine_restarts"] == 1


def test_a_running_engine_takes_the_commands_of_a_restarted_controller_within_3_cycles() -> None:
    controller = ControllerOnTheBus(FakeClock())
    down_at, up_at = 15, 20  # engine cycles: killed (no goodbye) during 15, a new process from 20 on
    engine_cycle = {"now": 0}

    def responder(msg: can.Message) -> list[can.Message]:
        codec = Codec.default()
        if codec.name_of(msg.arbitration_id) == "COMBUSTION":
            cycle = int(codec.decode(msg).signals["Cycle"])
            if cycle == down_at and controller.node is not None and engine_cycle["now"] < down_at:
                controller.node = None
            elif cycle == up_at and controller.node is None:
                controller.start()
            engine_cycle["now"] = cycle
        return controller(msg)

    rows = _engine_run(responder, 4.0)
    assert {int(s["SoiSource"]) for s in rows if down_at + 2 <= int(s["Cycle"]) <= up_at} != {COMMANDED}
    commanded = _first_commanded_cycle(rows, after_cycle=up_at)
    assert set(commanded) == set(range(1, 7)), commanded
    assert max(commanded.values()) <= up_at + RESUME_CYCLES, commanded
    assert {int(s["SoiSource"]) for s in rows if int(s["Cycle"]) > up_at + RESUME_CYCLES} == {COMMANDED}


def test_one_replayed_old_combustion_frame_is_not_taken_for_an_engine_restart() -> None:
    from tests.controller.test_node import engine_stream, make_node, sent

    node, bus = make_node(LawName.FEEDFORWARD)
    codec = Codec()
    combustion = 0
    for msg in engine_stream(codec, 50):
        node.on_frame(msg)
        if codec.name_of(msg.arbitration_id) == "COMBUSTION":
            combustion += 1
            if combustion == 6 * 40:  # a forged copy of cycle 5's first frame, CRC and counter valid
                values = {"Cylinder": 1, "Cycle": 5, "CA50": 8.1, "SOI": -6.0, "CA50Valid": 1, "SoiSource": 0}
                node.on_frame(codec.encode("COMBUSTION", values))
    assert node.summary(1.0)["engine_restarts"] == 0
    assert node.stats.ignored["COMBUSTION.old"] == 1
    cycles = {int(s["Cycle"]) for s in sent(node, bus, "SOI_CMD")}
    assert set(range(3, 51)) <= cycles  # commanded on without a gap
