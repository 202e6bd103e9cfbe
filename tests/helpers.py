"""Helpers for tests that read the nodes' bus logs. (Tests that run the nodes as real processes use
:class:`bench.nodes.NodeProcess`: readiness and the end of a run from the status channel.)"""

from __future__ import annotations

from pathlib import Path


def combustion_rows(log: str | Path) -> list[tuple[int, int, float, float]]:
    """(cylinder, cycle, CA50 CAD, applied SOI CAD) of every COMBUSTION frame in a bus log, in order."""
    import can

    from dbc import Codec

    codec = Codec.default()
    rows = []
    with can.LogReader(str(log)) as reader:
        for msg in reader:
            if codec.name_of(msg.arbitration_id) == "COMBUSTION":
                s = codec.decode(msg).signals
                rows.append((int(s["Cylinder"]), int(s["Cycle"]), float(s["CA50"]), float(s["SOI"])))
    return rows


def settle() -> None:
    """Loopback delivery is immediate, but leave the kernel a moment."""
    import time

    time.sleep(0.05)


def join_stepped(hub, count: int, socks: list | None = None) -> list:
    """``count`` clients through a bound hub's handshake (``< hi >``, open, rawmode), the hub driven step
    by step without its thread, each released (settled in: frames for it go out from then on). Returns
    the clients' sockets, in join order (``hub._clients`` holds the hub's side in the same order),
    appended to ``socks`` if given (so that a caller's cleanup closes them should a step fail)."""
    import socket

    socks = [] if socks is None else socks
    for _ in range(count):
        sock = socket.create_connection(("127.0.0.1", hub.port), timeout=2.0)
        socks.append(sock)
        hub._accept()
        client = list(hub._clients.values())[-1]
        assert sock.recv(64) == b"< hi >"
        for command in (b"< open hil0 >", b"< rawmode >"):
            sock.sendall(command)
            settle()
            hub._read(client)
            assert sock.recv(64) == b"< ok >"
        hub._release(client)
    return socks
