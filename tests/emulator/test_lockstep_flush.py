"""Lockstep flushes: a bus with ``send_many`` (:class:`transport.ResilientBus`) gets each flush's
frames in one call; the run sends and logs exactly what per-frame sends give, and a frame the
transport refused is neither logged nor counted as sent."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import can

from dbc import Codec
from emulator.config import load_engine_file
from emulator.node import EngineNode
from emulator.plant import Engine
from emulator.txpath import TX_BATCH

from .conftest import Commander, FakeBus, FakeClock, Recorder, make_scenario


class BatchBus(FakeBus):
    """The fake bus with ``send_many``: records each call's size; ``refuse`` picks frames it fails."""

    def __init__(self, clock: FakeClock, responder: Commander, refuse: Callable[[can.Message], bool]) -> None:
        super().__init__(clock, responder)
        self.refuse = refuse
        self.calls: list[int] = []

    def send_many(self, msgs: Sequence[can.Message]) -> list[bool]:
        self.calls.append(len(msgs))
        taken = []
        for msg in msgs:
            taken.append(not self.refuse(msg))
            if taken[-1]:
                self.send(msg)
            else:
                self.send_errors += 1
        return taken


def _run(
    make_bus: Callable[[FakeClock, Commander], FakeBus],
) -> tuple[EngineNode, FakeBus, list[can.Message]]:
    codec = Codec()
    plant, ecu = load_engine_file()
    clock = FakeClock()
    bus = make_bus(clock, Commander(codec))
    recorder = Recorder()
    node = EngineNode(
        bus, codec, Engine(plant, seed=0), make_scenario(duration_s=1.5), ecu, listener=recorder, clock=clock
    )
    node.run()
    return node, bus, recorder.messages


def _rows(log: list[can.Message]) -> list[tuple[float, int, bytes, bool]]:
    return [(m.timestamp, m.arbitration_id, bytes(m.data), m.is_rx) for m in log]


def test_a_lockstep_run_through_send_many_logs_the_same_frames_as_through_send_alone() -> None:
    _, plain, plain_log = _run(FakeBus)
    _, batched, batched_log = _run(lambda clock, commander: BatchBus(clock, commander, lambda _: False))
    assert _rows(batched_log) == _rows(plain_log)
    assert [_rows([m]) for m in batched.sent] == [_rows([m]) for m in plain.sent]
    assert isinstance(batched, BatchBus)
    assert sum(batched.calls) == len(batched.sent) > 3 * len(batched.calls)  # bursts, not frame by frame
    assert max(batched.calls) <= TX_BATCH


def test_a_frame_refused_in_a_flush_is_neither_logged_nor_counted_and_the_others_are() -> None:
    codec = Codec()

    def refuse(msg: can.Message) -> bool:
        return codec.name_of(msg.arbitration_id) == "COMBUSTION_DETAIL"

    node, bus, log = _run(lambda clock, commander: BatchBus(clock, commander, refuse))
    _, _, plain_log = _run(FakeBus)
    assert "COMBUSTION_DETAIL" not in node.stats.sent and node.stats.sent["COMBUSTION"] > 0
    assert bus.send_errors == node.stats.sent["COMBUSTION"]  # one COMBUSTION_DETAIL per report
    assert _rows(log) == [row for row, m in zip(_rows(plain_log), plain_log, strict=True) if not refuse(m)]
