"""ResilientBus: a lost transport is noticed (errors and the end of the stream alike), reconnected
with backoff and never spun on; only frames a CAN bus can carry are handed on."""

from __future__ import annotations

import time

import can
import pytest

from transport import ResilientBus, open_bus
from transport.bus import can_carry
from transport.hub import Hub


def _restart(port: int) -> Hub:
    deadline = time.monotonic() + 5
    while True:
        try:
            return Hub(port=port).start()
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def test_the_end_of_the_stream_is_a_lost_transport_that_is_reconnected_without_spinning() -> None:
    hub = Hub(port=0).start()
    port = hub.port
    config = {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": port}
    bus = ResilientBus(config, retry_s=0.05)
    try:
        hub.stop()  # python-can's client now reads the end of the stream: recv returns None at once
        calls, start = 0, time.monotonic()
        while time.monotonic() - start < 1.0:
            assert bus.recv(0.1) is None
            calls += 1
        assert calls <= 15, f"{calls} calls of recv(0.1) in 1 s: spinning"
        assert bus.recv_errors == 1  # the end of the stream, once; then reopen attempts, not errors
        hub = _restart(port)
        with open_bus(config) as other:
            deadline = time.monotonic() + 5
            got = None
            while got is None and time.monotonic() < deadline:
                other.send(can.Message(arbitration_id=0x18FF1000, data=b"\x07"))
                got = bus.recv(0.1)
            assert got is not None and bytes(got.data) == b"\x07"
            assert bus.reopens >= 1
    finally:
        bus.shutdown()
        hub.stop()


def test_reconnect_attempts_back_off_while_the_transport_stays_down() -> None:
    with Hub(port=0) as hub:
        config = {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": hub.port}
        bus = ResilientBus(config, retry_s=0.05, max_retry_s=0.4)
    attempts = []
    real = bus._open
    bus._open = lambda: attempts.append(time.monotonic()) or real()  # type: ignore[method-assign]
    start = time.monotonic()
    while time.monotonic() - start < 2.0:
        bus.recv(0.05)
    gaps = [b - a for a, b in zip(attempts, attempts[1:], strict=False)]
    assert 4 <= len(attempts) <= 12, attempts
    assert gaps[-1] >= 0.35 and gaps[0] < 0.2, gaps  # 0.05, 0.1, 0.2, 0.4, 0.4 ...
    bus.shutdown()


@pytest.mark.parametrize(
    "msg",
    [
        can.Message(arbitration_id=-31, is_extended_id=False, data=b"\x01", check=False),
        can.Message(arbitration_id=0x800, is_extended_id=False, data=b"\x01", check=False),
        can.Message(arbitration_id=0x20000000, is_extended_id=True, data=b"\x01", check=False),
        can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(9), check=False),
    ],
)
def test_a_frame_no_can_bus_carries_is_dropped_and_counted(msg: can.Message) -> None:
    assert not can_carry(msg)
    config = {"interface": "virtual", "channel": "resilient-test", "receive_own_messages": False}
    with can.Bus(**config) as other:
        bus = ResilientBus(config)
        try:
            other.send(msg)
            assert bus.recv(0.2) is None
            assert bus.frames_malformed == 1
            other.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\x02"))
            got = bus.recv(0.2)
            assert got is not None and got.arbitration_id == 0x7FF
        finally:
            bus.shutdown()


@pytest.mark.parametrize(
    "msg",
    [
        can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""),
        can.Message(arbitration_id=0x1FFFFFFF, is_extended_id=True, data=bytes(8)),
        can.Message(arbitration_id=0, is_extended_id=True, is_remote_frame=True, dlc=8),
        can.Message(arbitration_id=0x1FFFFFFF, is_extended_id=True, is_error_frame=True, data=b"\x00"),
    ],
)
def test_every_frame_a_can_bus_carries_is_handed_on(msg: can.Message) -> None:
    assert can_carry(msg)
