"""ResilientBus.send_many: a burst of frames in one write on socketcand (python-can's own text,
joined), one ``send`` per frame on every other interface; either way the same frames, in order,
and failures counted as :meth:`ResilientBus.send` counts them."""

from __future__ import annotations

import uuid

import can
from can.interfaces.socketcand.socketcand import convert_can_message_to_ascii_message

from transport import ResilientBus, open_bus
from transport.hub import Hub


def _burst(n: int) -> list[can.Message]:
    """``n`` frames of both id formats and every length 0..8 (the sequence number in the id)."""
    frames = []
    for i in range(n):
        if i % 3 == 0:
            frames.append(can.Message(arbitration_id=0x100 + i, is_extended_id=False, data=bytes(i % 9)))
        else:
            frames.append(can.Message(arbitration_id=0x18FF0000 + i, data=bytes(range(i % 9))))
    return frames


def _key(msg: can.Message) -> tuple[int, bool, bytes]:
    return msg.arbitration_id, msg.is_extended_id, bytes(msg.data)


def _receive(bus: can.BusABC, n: int) -> list[can.Message]:
    got = []
    while len(got) < n:
        msg = bus.recv(2.0)
        assert msg is not None, f"lost after {len(got)} of {n} frames"
        got.append(msg)
    return got


def _virtual_config() -> dict:
    return {"interface": "virtual", "channel": f"send-many-{uuid.uuid4().hex}"}


def test_on_socketcand_a_burst_of_64_frames_is_one_write_of_python_cans_own_text(hub_config: dict) -> None:
    frames = _burst(64)
    with ResilientBus(hub_config) as bus, open_bus(hub_config) as listener:
        writes: list[str] = []
        write = bus._write_text
        bus._write_text = lambda text: writes.append(text) or write(text)
        assert bus.send_many(frames) == [True] * 64
        got = _receive(listener, 64)
    assert writes == ["".join(convert_can_message_to_ascii_message(m) for m in frames)]
    assert [_key(m) for m in got] == [_key(m) for m in frames]
    assert bus.send_errors == 0


def test_on_socketcand_the_frames_arrive_as_the_same_frames_sent_one_by_one_do(hub_config: dict) -> None:
    frames = _burst(30)
    with ResilientBus(hub_config) as bus, open_bus(hub_config) as listener:
        for msg in frames:
            assert bus.send(msg)
        one_by_one = _receive(listener, 30)
        assert bus.send_many(frames) == [True] * 30
        joined = _receive(listener, 30)
        assert listener.recv(0.1) is None
    assert [_key(m) for m in joined] == [_key(m) for m in one_by_one]


def test_a_failed_joined_write_counts_every_frame_as_failed_sends_do_and_the_bus_is_reopened() -> None:
    with Hub(port=0) as hub:
        config = {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": hub.port}
        joined, one_by_one = ResilientBus(config), ResilientBus(config)

        def broken(*_: object) -> None:
            raise BrokenPipeError(32, "Broken pipe")

        joined._write_text = broken
        one_by_one._bus.send = broken  # type: ignore[union-attr, method-assign]
        frames = _burst(5)
        assert joined.send_many(frames) == [False] * 5
        assert [one_by_one.send(m) for m in frames] == [False] * 5
        assert joined.send_errors == one_by_one.send_errors == 5
        assert not joined.is_open and not one_by_one.is_open  # dropped, to be reopened after retry_s
        assert joined.last_error == one_by_one.last_error == "[Errno 32] Broken pipe"
        joined._next_try = 0.0
        with open_bus(config) as listener:
            assert joined.send_many(frames) == [True] * 5
            assert joined.reopens == 1
            assert [_key(m) for m in _receive(listener, 5)] == [_key(m) for m in frames]
        joined.shutdown()
        one_by_one.shutdown()


def test_on_any_other_interface_send_many_is_one_send_per_frame_in_order() -> None:
    config = _virtual_config()
    frames = _burst(20)
    with ResilientBus(config) as bus, can.Bus(**config) as listener:
        sent: list[can.Message] = []
        send = bus._bus.send  # type: ignore[union-attr]
        bus._bus.send = lambda msg, timeout=None: sent.append(msg) or send(msg, timeout)  # type: ignore[union-attr, method-assign]
        assert bus.send_many(frames) == [True] * 20
        got = _receive(listener, 20)
    assert sent == frames
    assert [_key(m) for m in got] == [_key(m) for m in frames]


def test_on_any_other_interface_a_refused_frame_is_counted_and_the_rest_still_go() -> None:
    config = _virtual_config()
    frames = _burst(4)
    with ResilientBus(config) as bus, can.Bus(**config) as listener:
        send = bus._bus.send  # type: ignore[union-attr]

        def refuse_the_second(msg: can.Message, timeout: float | None = None) -> None:
            if msg is frames[1]:
                raise can.CanOperationError("Transmit buffer full")
            send(msg, timeout)

        bus._bus.send = refuse_the_second  # type: ignore[union-attr, method-assign]
        assert bus.send_many(frames) == [True, False, True, True]
        assert bus.send_errors == 1 and bus.is_open  # an interface that fails in place stays open
        got = _receive(listener, 3)
    assert [_key(m) for m in got] == [_key(m) for m in (frames[0], frames[2], frames[3])]


def test_send_many_of_no_frames_sends_nothing(hub_config: dict) -> None:
    with ResilientBus(hub_config) as bus, open_bus(hub_config) as listener:
        assert bus.send_many([]) == []
        assert listener.recv(0.1) is None
