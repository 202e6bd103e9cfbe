"""A bus flood cannot delay the engine's schedule: the receive path is bounded per scheduler tick,
foreign traffic beyond a tick's share is shed (read, counted, not logged), and the controller's
commands still get through. Realtime mode on a fake clock where every frame read costs time."""

from __future__ import annotations

import can

from emulator.node import FOREIGN_LOG_PER_TICK, SimMode
from tests.emulator.conftest import Commander, FakeBus, FakeClock, Recorder, make_scenario

FRAME_COST_S = 20e-6  #: wall time one received frame costs the node (read + handling)
FLOOD_FRAMES = 300_000  #: 6 s worth of reads at that cost: far more than the 1 s run can take


class FloodedBus(FakeBus):
    """The fake bus with a flood of foreign frames behind the peer's answers: every read returns a
    frame at once and costs :data:`FRAME_COST_S` of the fake clock."""

    def __init__(self, clock: FakeClock, responder) -> None:
        super().__init__(clock, responder)
        self.flood_left = FLOOD_FRAMES

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self.inbox or not self.flood_left:
            return super().recv(timeout)
        assert self.clock is not None
        self.flood_left -= 1
        self.clock.advance(FRAME_COST_S)
        return can.Message(arbitration_id=0x123 + self.flood_left % 256, is_extended_id=False, data=b"\x01")


def _flooded_run(codec, duration_s: float = 1.0):
    from emulator.config import load_engine_file
    from emulator.node import EngineNode
    from emulator.plant import Engine

    plant, ecu = load_engine_file()
    clock = FakeClock()
    bus = FloodedBus(clock, Commander(codec))
    recorder = Recorder()
    node = EngineNode(bus, codec, Engine(plant, seed=0), make_scenario(duration_s), ecu,
                      mode=SimMode.REALTIME, listener=recorder, clock=clock)  # fmt: skip
    return node.run(), bus, recorder


def test_under_a_flood_the_realtime_schedule_keeps_p99_lateness_below_2_ms(codec) -> None:
    summary, bus, _ = _flooded_run(codec)
    assert bus.flood_left < FLOOD_FRAMES - 10_000  # the flood was there all along
    assert summary["lateness_ms"]["cyclic"]["p99"] < 2.0, summary["lateness_ms"]
    assert summary["lateness_ms"]["combustion"]["p99"] < 2.0, summary["lateness_ms"]
    assert summary["sim_time_s"] >= 0.98 and summary["wall_time_s"] < 1.05


def test_foreign_frames_beyond_a_ticks_share_are_shed_counted_and_not_logged(codec) -> None:
    summary, bus, recorder = _flooded_run(codec)
    read = FLOOD_FRAMES - bus.flood_left
    assert summary["foreign_frames"] + summary["frames_shed"] == read
    assert summary["frames_shed"] > 0
    logged_foreign = sum(1 for m in recorder.messages if m.is_rx and not m.is_extended_id)
    assert logged_foreign == summary["foreign_frames"]
    ticks = summary["frames_sent"]  # every scheduler tick sends at least one frame
    assert logged_foreign <= FOREIGN_LOG_PER_TICK * sum(ticks.values())


def test_the_controllers_commands_get_through_the_flood(codec) -> None:
    summary, _, _ = _flooded_run(codec)
    assert summary["commands_accepted"] > 0.8 * 6 * (10 - 2)  # 1 s at 1200 rpm: 10 cycles, commanded from 3
    assert summary["commands_rejected"] == {}
