"""The hub writes once per read: the frames of one burst a client sent reach every other client in
order, in one ``send`` per receiver (not one per frame), and the sender's own answers likewise.
Driven step by step without the hub's thread, with the clients' sockets counting the hub's sends."""

from __future__ import annotations

import socket
import time
from collections import Counter
from collections.abc import Iterator

import pytest

from tests.helpers import join_stepped
from transport.hub import Hub

#: The hub's ``send`` calls per client socket (by file descriptor).
SENDS: Counter[int] = Counter()


class CountingSocket(socket.socket):
    """A socket that counts its ``send`` calls (same layout: a live socket's class is swapped)."""

    __slots__ = ()

    def send(self, data, flags: int = 0) -> int:  # type: ignore[no-untyped-def, override]
        SENDS[self.fileno()] += 1
        return super().send(data, flags)


def _settle() -> None:
    time.sleep(0.05)  # loopback delivery is immediate, but leave the kernel a moment


@pytest.fixture
def stepped_hub() -> Iterator[tuple[Hub, list[socket.socket], list]]:
    """A bound hub (no thread) with three clients through the handshake and settled in; their
    hub-side sockets count sends from then on. Yields (hub, client sockets, hub-side clients)."""
    hub = Hub(port=0)
    hub.bind()
    socks: list[socket.socket] = []
    try:
        join_stepped(hub, 3, socks)
        clients = list(hub._clients.values())
        for client in clients:
            client.sock.__class__ = CountingSocket
        SENDS.clear()
        yield hub, socks, clients
    finally:
        for sock in socks:
            sock.close()
        hub._close_all()


def _read_frames(sock: socket.socket, n: int) -> list[tuple[bytes, bytes]]:
    """(id, data) of the next ``n`` ``< frame ID SECS DATA >`` messages."""
    got = b""
    while got.count(b">") < n:
        got += sock.recv(65536)
    frames = [f.split() for f in got.split(b">")[:n]]
    return [(f[2], f[4] if len(f) > 4 else b"") for f in frames]


def test_a_burst_of_64_frames_in_one_read_reaches_each_receiver_in_order_in_one_send(stepped_hub) -> None:
    hub, (talker, first, second), clients = stepped_hub
    talker.sendall(b"".join(b"< send 18FF%04X 2 %x %x >" % (i, i, 255 - i) for i in range(64)))
    _settle()
    hub._read(clients[0])
    expected = [(b"18FF%04X" % i, b"%02X%02X" % (i, 255 - i)) for i in range(64)]
    for receiver in (first, second):
        receiver.settimeout(2.0)
        assert _read_frames(receiver, 64) == expected
    assert SENDS[clients[1].sock.fileno()] == SENDS[clients[2].sock.fileno()] == 1
    assert SENDS[clients[0].sock.fileno()] == 0  # no echo, no answer
    assert hub.frames_forwarded == 64


def test_the_answers_to_one_reads_bad_frames_go_back_in_one_send_and_the_good_frames_on(stepped_hub) -> None:
    hub, (talker, first, _), clients = stepped_hub
    talker.sendall(b"< send 123 1 1 >< send 800 1 1 >< send 124 1 2 >< send 12 1 1 >")
    _settle()
    hub._read(clients[0])
    talker.settimeout(2.0)
    answers = b""
    while answers.count(b">") < 2:
        answers += talker.recv(256)
    assert answers == b"< error bad frame >< error bad frame >"
    first.settimeout(2.0)
    assert _read_frames(first, 2) == [(b"123", b"01"), (b"124", b"02")]
    assert SENDS[clients[0].sock.fileno()] == SENDS[clients[1].sock.fileno()] == 1


def test_frames_of_two_reads_go_out_in_two_sends_in_the_order_sent(stepped_hub) -> None:
    hub, (talker, first, _), clients = stepped_hub
    for burst in (b"< send 100 1 1 >< send 101 1 2 >", b"< send 102 1 3 >"):
        talker.sendall(burst)
        _settle()
        hub._read(clients[0])
    first.settimeout(2.0)
    assert _read_frames(first, 3) == [(b"100", b"01"), (b"101", b"02"), (b"102", b"03")]
    assert SENDS[clients[1].sock.fileno()] == 2
