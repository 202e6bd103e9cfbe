"""Realtime: an event that is not a latch is computed ahead of its deadline and its frames leave at the
deadline; a latch is never taken before its deadline (a command may come until then); lateness is the
frame's actual send time past its deadline. A fake clock where a poll of the bus costs a little time."""

from __future__ import annotations

import os

import can
import pytest

from emulator import crank
from emulator.config import load_engine_file
from emulator.node import EngineNode, SimMode
from emulator.plant import Engine
from emulator.rxpath import COMMAND_POLL_S
from emulator.txpath import PREPARE_LEAD_S, RELEASE_SPIN_S, polling_windows
from tests.emulator.conftest import Commander, FakeBus, FakeClock, Recorder, make_scenario

POLL_COST_S = 5e-6  #: wall time one poll of an empty bus (``recv(0)``) costs on the fake clock
COMPUTE_COST_S = 100e-6  #: wall time one advance of the plant costs on the fake clock


class PolledBus(FakeBus):
    """The fake bus, where a poll of an empty inbox costs :data:`POLL_COST_S`; keeps each frame's send
    time on the fake clock."""

    def __init__(self, clock: FakeClock, responder) -> None:
        super().__init__(clock, responder)
        self.sent_at: list[float] = []

    def send(self, msg: can.Message) -> bool:
        assert self.clock is not None
        self.sent_at.append(self.clock.now)
        return super().send(msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if not self.inbox and not timeout and self.clock is not None:
            self.clock.advance(POLL_COST_S)
        return super().recv(timeout)


def _realtime_node(codec, monkeypatch, duration_s: float = 0.5) -> tuple[EngineNode, PolledBus, FakeClock]:
    """A realtime node on the polled bus whose plant costs :data:`COMPUTE_COST_S` per advance (patched
    on the class, so the warm-up's copy of the engine costs the same and advances only itself)."""
    plant, ecu = load_engine_file()
    clock = FakeClock()
    bus = PolledBus(clock, Commander(codec))
    engine = Engine(plant, seed=0)
    advance = Engine.advance

    def costly_advance(self: Engine, dt_s: float) -> None:
        advance(self, dt_s)
        clock.advance(COMPUTE_COST_S)

    monkeypatch.setattr(Engine, "advance", costly_advance)
    node = EngineNode(bus, codec, engine, make_scenario(duration_s), ecu,
                      mode=SimMode.REALTIME, listener=Recorder(), clock=clock)  # fmt: skip
    node._release_spin_s, node._command_poll_s = RELEASE_SPIN_S, COMMAND_POLL_S  # whatever the CPUs here
    return node, bus, clock


def test_realtime_frames_leave_at_their_deadline_not_before(codec, monkeypatch) -> None:
    node, bus, _ = _realtime_node(codec, monkeypatch)
    node.run()
    late_s = [at - node._wall_deadline(msg.timestamp) for msg, at in zip(bus.sent, bus.sent_at, strict=True)]
    assert len(late_s) > 100
    assert min(late_s) >= 0.0
    assert max(late_s) < 2 * POLL_COST_S  # released at the first poll past the deadline


class LateWakingBus(PolledBus):
    """The polled bus where a sleeping ``recv`` that times out returns ``wake_s`` late (a VM's timer)."""

    wake_s = 0.5 * RELEASE_SPIN_S

    def recv(self, timeout: float | None = None) -> can.Message | None:
        msg = super().recv(timeout)
        if msg is None and timeout and self.clock is not None:
            self.clock.advance(self.wake_s)
        return msg


def test_realtime_frames_are_on_time_though_a_sleep_wakes_late(codec, monkeypatch) -> None:
    node, bus, _ = _realtime_node(codec, monkeypatch)
    late_bus = LateWakingBus(bus.clock, bus.responder)
    node.bus = late_bus
    node.run()
    late_s = [
        at - node._wall_deadline(m.timestamp) for m, at in zip(late_bus.sent, late_bus.sent_at, strict=True)
    ]
    assert len(late_s) > 100
    assert max(late_s) < 2 * POLL_COST_S  # the sleep ended RELEASE_SPIN_S early; polling met the deadline


def test_realtime_plant_is_advanced_before_the_deadline_of_the_frame_it_feeds(codec, monkeypatch) -> None:
    node, _, clock = _realtime_node(codec, monkeypatch)
    advanced: list[tuple[float, float]] = []  # (simulated s reached, fake wall s when it was computed)
    advance = Engine.advance  # the costly one

    def recording_advance(self: Engine, dt_s: float) -> None:
        advance(self, dt_s)  # costs COMPUTE_COST_S
        if self is node.engine:  # not the warm-up's copy
            advanced.append((node.t + dt_s, clock.now))

    monkeypatch.setattr(Engine, "advance", recording_advance)
    node.run()
    ahead_s = [node._wall_deadline(t) - wall for t, wall in advanced]
    assert sum(1 for a in ahead_s if a > 0.5 * PREPARE_LEAD_S - COMPUTE_COST_S) > 0.5 * len(ahead_s)


def test_realtime_latch_is_never_taken_before_its_deadline(codec, monkeypatch) -> None:
    node, _, clock = _realtime_node(codec, monkeypatch)
    early_s: list[float] = []
    on_crank = node._on_crank

    def recording(event: crank.CrankEvent) -> None:
        if event.kind is crank.Kind.LATCH:
            early_s.append(node._wall_deadline(node.t) - clock.now)
        on_crank(event)

    node._on_crank = recording  # type: ignore[method-assign]
    node.run()
    assert len(early_s) >= 20  # 0.5 s at 1200 rpm: 30 latches
    assert max(early_s) <= 0.0


def test_realtime_lateness_is_measured_when_the_frame_is_sent(codec, monkeypatch) -> None:
    node, _, _ = _realtime_node(codec, monkeypatch)
    summary = node.run()
    for kind in ("cyclic", "combustion"):
        lateness_ms = summary["lateness_ms"][kind]
        # the plant's cost was paid before the deadline: the frames are late by one poll at most
        assert 0.0 <= lateness_ms["p50"] <= lateness_ms["max"] < 2e3 * POLL_COST_S, (kind, lateness_ms)


WAKE_COST_S = 100e-6  #: a sleeping ``recv`` that a frame ends returns this late (the kernel's wake-up)


class DelayedAnswerBus(PolledBus):
    """The polled bus whose peer's answers arrive ``delay_s`` after the frame they answer (a sleeping
    ``recv`` returns them :data:`WAKE_COST_S` later, a poll at once); keeps every ``recv`` as (fake
    wall s, timeout)."""

    def __init__(self, clock: FakeClock, responder, delay_s: float | None) -> None:
        super().__init__(clock, responder)
        self.delay_s = delay_s
        self.pending: list[tuple[float, can.Message]] = []
        self.recvs: list[tuple[float, float | None]] = []

    def send(self, msg: can.Message) -> bool:
        assert self.clock is not None and self.responder is not None
        self.sent_at.append(self.clock.now)
        self.sent.append(msg)
        if self.delay_s is not None:
            self.pending += [(self.clock.now + self.delay_s, m) for m in self.responder(msg) or ()]
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        assert self.clock is not None
        self.recvs.append((self.clock.now, timeout))
        if self.pending and self.pending[0][0] <= self.clock.now + (timeout or 0.0):
            due, msg = self.pending.pop(0)
            self.clock.now = max(self.clock.now, due + (WAKE_COST_S if timeout else 0.0))
            return msg
        return super().recv(timeout)


def _delayed_run(
    codec, delay_s: float | None, release_spin_s: float = RELEASE_SPIN_S
) -> tuple[EngineNode, DelayedAnswerBus, dict]:
    plant, ecu = load_engine_file()
    clock = FakeClock()
    bus = DelayedAnswerBus(clock, Commander(codec), delay_s)
    node = EngineNode(bus, codec, Engine(plant, seed=0), make_scenario(0.5), ecu,
                      mode=SimMode.REALTIME, listener=Recorder(), clock=clock)  # fmt: skip
    node._release_spin_s, node._command_poll_s = release_spin_s, COMMAND_POLL_S  # whatever the CPUs here
    return node, bus, node.run()


def _combustion_sent_at(codec, bus: PolledBus) -> list[float]:
    return [
        at
        for msg, at in zip(bus.sent, bus.sent_at, strict=True)
        if codec.name_of(msg.arbitration_id) == "COMBUSTION"
    ]


def test_realtime_engine_polls_for_the_command_a_combustion_frame_asks_for(codec) -> None:
    node, bus, summary = _delayed_run(codec, delay_s=0.3e-3)
    assert summary["commands_accepted"] >= 15
    # met at once by a polling node, not woken (a wake-up would add WAKE_COST_S)
    assert summary["loop_latency_ms"]["p50"] == pytest.approx(0.3, abs=0.02)
    for sent in _combustion_sent_at(codec, bus)[3:]:
        waits = [timeout for at, timeout in bus.recvs if sent <= at < sent + 0.3e-3]
        assert waits and set(waits) == {0.0}


def test_realtime_engine_stops_polling_for_a_command_that_does_not_come(codec) -> None:
    node, bus, _ = _delayed_run(codec, delay_s=None, release_spin_s=0.0)  # the controller never answers
    polled_s = POLL_COST_S * sum(1 for _, timeout in bus.recvs if timeout == 0.0)
    n_combustion = len(_combustion_sent_at(codec, bus))
    # polling: COMMAND_POLL_S after each COMBUSTION frame (less where the next event comes first), no more
    assert 0.5 * n_combustion * COMMAND_POLL_S <= polled_s <= n_combustion * (COMMAND_POLL_S + POLL_COST_S)


def test_polling_windows_are_off_where_the_process_has_one_cpu(monkeypatch) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert polling_windows() == (0.0, 0.0)


def test_polling_windows_are_on_where_the_process_has_two_cpus(monkeypatch) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    assert polling_windows() == (RELEASE_SPIN_S, COMMAND_POLL_S)


def test_realtime_frames_computed_before_a_lost_address_claim_are_not_sent_from_it(codec) -> None:
    from j1939.config import EngineJ1939
    from tests.j1939.conftest import claim_frame

    plant, ecu = load_engine_file()
    clock = FakeClock()
    injected: dict[str, int] = {}

    class ContendingBus(PolledBus):
        """A claim of the engine's address 0x00 by NAME 0 (which beats every NAME) arrives 1 s into the
        run while frames the engine computed wait for their release."""

        def recv(self, timeout: float | None = None) -> can.Message | None:
            if not injected and node.t > 1.0 and node._txq:
                injected["sent_before"] = len(self.sent)
                injected["queued"] = len(node._txq)
                return claim_frame(0, 0x00)
            return super().recv(timeout)

    bus = ContendingBus(clock, Commander(codec))
    node = EngineNode(bus, codec, Engine(plant, seed=0), make_scenario(1.5), ecu, mode=SimMode.REALTIME,
                      listener=Recorder(), clock=clock, j1939=EngineJ1939())  # fmt: skip
    node.run()
    assert injected["queued"] > 0
    services = {"ADDRESS_CLAIMED", "REQUEST", "DM1", "TP_CM", "TP_DT", "ACK"}
    after = [
        codec.name_of(m.arbitration_id)
        for m in bus.sent[injected["sent_before"] :]
        if m.arbitration_id & 0xFF == 0x00
    ]
    assert not [name for name in after if name not in services]  # J1939-81: the node that lost stays silent
