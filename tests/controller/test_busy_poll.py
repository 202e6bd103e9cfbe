"""``--busy-poll``: the controller polls without sleeping from POLL_AHEAD_S before the next COMBUSTION
frame is due (the last one's arrival plus the gap between the last two) until half a gap after it, and
sleeps otherwise."""

from __future__ import annotations

import pytest

from controller.model import load_model
from controller.node import ControllerNode
from controller.pacing import POLL_AHEAD_S
from controller.supervisor import ControllerConfig, LawName
from dbc import Codec
from tests.controller.test_node import SLOT_S, MemoryBus, engine_stream


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _node_after_one_slot(busy_poll: bool, gap_s: float = SLOT_S) -> tuple[ControllerNode, Clock]:
    """A node that saw two firing slots of the engine (EEC1 at 1200 rpm), their COMBUSTION frames
    ``gap_s`` apart on its clock, the second one last."""
    clock = Clock()
    codec = Codec()
    node = ControllerNode(MemoryBus(), codec, load_model(None), ControllerConfig(), LawName.ADAPTIVE,
                          clock=clock, busy_poll=busy_poll)  # fmt: skip
    seen = 0
    for msg in engine_stream(codec, 1):
        if codec.name_of(msg.arbitration_id) == "COMBUSTION":
            clock.now += gap_s if seen else 0.0
            seen += 1
        node.on_frame(msg)
        if seen == 2:
            break
    return node, clock


@pytest.mark.parametrize("before_s", [0.5 * POLL_AHEAD_S, 0.0])
def test_busy_poll_does_not_sleep_just_before_the_next_combustion_frame_is_due(before_s: float) -> None:
    node, clock = _node_after_one_slot(busy_poll=True)
    clock.now += SLOT_S - before_s
    assert node._wait_s() == 0.0


def test_busy_poll_sleeps_until_the_poll_window_earlier_in_the_slot() -> None:
    node, clock = _node_after_one_slot(busy_poll=True)
    clock.now += 0.25 * SLOT_S
    assert node._wait_s() == pytest.approx(0.75 * SLOT_S - POLL_AHEAD_S)


def test_busy_poll_sleeps_again_half_a_slot_after_a_frame_that_did_not_come() -> None:
    node, clock = _node_after_one_slot(busy_poll=True)
    clock.now += 1.6 * SLOT_S
    assert node._wait_s() > 0.0


def test_without_busy_poll_the_controller_sleeps_when_the_frame_is_due() -> None:
    node, clock = _node_after_one_slot(busy_poll=False)
    clock.now += SLOT_S
    assert node._wait_s() > 0.0


def test_busy_poll_window_follows_the_measured_gap_not_the_speed_signal() -> None:
    node, clock = _node_after_one_slot(busy_poll=True, gap_s=2 * SLOT_S)  # an engine at half time scale
    clock.now += 1.5 * SLOT_S  # where the speed signal would put the frame: half a gap early
    assert node._wait_s() == pytest.approx(0.5 * SLOT_S - POLL_AHEAD_S)
    clock.now += 0.5 * SLOT_S
    assert node._wait_s() == 0.0


def test_busy_poll_sleeps_before_any_combustion_frame_came() -> None:
    clock = Clock()
    node = ControllerNode(MemoryBus(), Codec(), load_model(None), ControllerConfig(), LawName.ADAPTIVE,
                          clock=clock, busy_poll=True)  # fmt: skip
    assert node._wait_s() > 0.0


def test_busy_poll_is_in_the_summary() -> None:
    node, _ = _node_after_one_slot(busy_poll=True)
    assert node.summary(1.0)["busy_poll"] is True


def test_busy_poll_on_one_cpu_is_refused_with_one_line(capsys) -> None:
    from controller.__main__ import main

    assert main(["--busy-poll", "--affinity", "0", "--check"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--busy-poll: needs at least 2 CPUs, but this process may use 1" in err[0]
