"""The hub stays up whatever its clients do: out of file descriptors, sockets that fail, clients
that join while traffic flows, and clients that leave with frames of theirs unforwarded."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import can

from transport import open_bus

REPO = Path(__file__).resolve().parents[1]
FD_LIMIT = 64  #: the hub's RLIMIT_NOFILE in the descriptor test


def _hub_process(fd_limit: int | None = None) -> tuple[subprocess.Popen, int]:
    """``can-hub`` on a free port in a subprocess (optionally with a lowered descriptor limit)."""
    code = "import resource, sys\n"
    if fd_limit is not None:
        code += f"resource.setrlimit(resource.RLIMIT_NOFILE, ({fd_limit}, {fd_limit}))\n"
    code += "from transport.hub import main\nsys.exit(main(['--port', '0']))\n"
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None
    banner = proc.stderr.readline()
    match = re.search(r"127\.0\.0\.1:(\d+);", banner)
    assert match, banner
    return proc, int(match.group(1))


def _config(port: int) -> dict:
    return {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": port}


def _frame_passes(port: int) -> bool:
    with open_bus(_config(port)) as a, open_bus(_config(port)) as b:
        a.send(can.Message(arbitration_id=0x18FF1000, data=b"\x01\x02"))
        msg = b.recv(2.0)
        return msg is not None and bytes(msg.data) == b"\x01\x02"


def test_the_hub_out_of_file_descriptors_refuses_connections_and_keeps_serving_its_clients() -> None:
    proc, port = _hub_process(FD_LIMIT)
    extra: list[socket.socket] = []
    try:
        with open_bus(_config(port)) as talker, open_bus(_config(port)) as listener:
            refused = 0
            for _ in range(2 * FD_LIMIT):  # far more connections than the hub has descriptors
                try:
                    extra.append(socket.create_connection(("127.0.0.1", port), timeout=2.0))
                except OSError:
                    refused += 1
            time.sleep(0.3)
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            talker.send(can.Message(arbitration_id=0x0CF00400, data=b"\xaa"))
            msg = listener.recv(2.0)  # the clients it had keep their bus
            assert msg is not None and bytes(msg.data) == b"\xaa"
            for sock in extra:  # connections beyond the limit were closed at once, not left hanging
                sock.settimeout(1.0)
                try:
                    refused += sock.recv(64) == b""
                except (ConnectionResetError, TimeoutError):
                    pass
            assert refused >= FD_LIMIT
        for sock in extra:
            sock.close()
        extra.clear()
        time.sleep(0.3)
        assert _frame_passes(port)  # and new clients are served once descriptors are free again
        assert proc.poll() is None
    finally:
        for sock in extra:
            sock.close()
        proc.terminate()
        proc.wait(10)


def test_a_client_joining_a_busy_hub_reads_its_rawmode_reply_alone(hub, hub_config: dict) -> None:
    """python-can's client reads the reply to ``< rawmode >`` with one recv and expects exactly
    ``< ok >``: no frame may follow it before the client had time to read it, even when the client
    is slow to be scheduled (here: 50 ms) while another client keeps sending."""
    import threading

    stop = threading.Event()

    def talk() -> None:
        with open_bus(hub_config) as talker:
            while not stop.is_set():
                talker.send(can.Message(arbitration_id=0x18FF1000, data=b"\x01"))
                time.sleep(0.001)

    thread = threading.Thread(target=talk, daemon=True)
    thread.start()
    try:
        for _ in range(3):
            with socket.create_connection(("127.0.0.1", hub.port), timeout=2.0) as sock:
                assert sock.recv(64) == b"< hi >"
                sock.sendall(b"< open hil0 >")
                assert sock.recv(64) == b"< ok >"
                sock.sendall(b"< rawmode >")
                time.sleep(0.05)
                assert sock.recv(256) == b"< ok >"
                got = b""
                while b"< frame " not in got:  # and then the traffic comes, nothing of it lost
                    got += sock.recv(4096)
    finally:
        stop.set()
        thread.join(5)


def test_python_cans_client_joins_a_busy_hub_every_time(hub, hub_config: dict) -> None:
    import threading

    stop = threading.Event()

    def talk() -> None:
        with open_bus(hub_config) as talker:
            while not stop.is_set():
                talker.send(can.Message(arbitration_id=0x18FF1000, data=b"\x01"))
                time.sleep(0.0005)

    thread = threading.Thread(target=talk, daemon=True)
    thread.start()
    try:
        for _ in range(30):
            with can.Bus(**hub_config) as bus:
                assert bus.recv(2.0) is not None
    finally:
        stop.set()
        thread.join(5)


def test_a_client_that_resets_its_connection_mid_stream_costs_the_others_nothing(
    hub, hub_config: dict
) -> None:
    import struct

    with open_bus(hub_config) as talker, open_bus(hub_config) as listener:
        for i in range(20):
            sock = socket.create_connection(("127.0.0.1", hub.port), timeout=2.0)
            sock.sendall(b"< open hil0 >< rawmode >< send 123 1 0" + str(i % 10).encode() + b" >")
            talker.send(can.Message(arbitration_id=0x100, is_extended_id=False, data=b"\x55"))
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            sock.close()  # RST
        talker.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\xee"))
        seen = []
        while (msg := listener.recv(1.0)) is not None:
            seen.append(msg.arbitration_id)
        assert (seen.count(0x100), seen.count(0x7FF), seen.count(0x123)) == (20, 1, 20)


RUNS = 3  #: players in a row
PLAYER = """
import sys, time, can
config = dict(interface="socketcand", channel="hil0", host="127.0.0.1", port=int(sys.argv[1]))
with can.Bus(**config) as bus:  # python-can's defaults, as can.player uses them (no TCP_NODELAY)
    time.sleep(0.15)  # the others' frames pile up unread in it
    for i in range(40):
        bus.send(can.Message(arbitration_id=int(sys.argv[2]), is_extended_id=False, data=bytes([i])))
        time.sleep(0.0002)  # paced, as a replayed log (fast)
"""


def test_every_frame_a_client_sent_before_it_closed_is_forwarded_while_other_traffic_flows() -> None:
    """``can.player`` into the hub: it sends and shuts down with the others' frames unread (its
    kernel then resets the connection and drops what it still holds back, so the hub must take
    every frame at once). The hub runs as its own process, as ``can-hub`` does."""
    import threading

    proc, port = _hub_process()
    hub_config = _config(port)
    stop = threading.Event()

    def talk() -> None:
        with open_bus(hub_config) as talker:
            while not stop.is_set():
                talker.send(can.Message(arbitration_id=0x18FF1000, data=b"\x01"))
                time.sleep(0.0005)

    with open_bus(hub_config) as listener:
        thread = threading.Thread(target=talk, daemon=True)
        thread.start()
        try:
            for run in range(RUNS):
                subprocess.run([sys.executable, "-c", PLAYER, str(port), str(0x200 + run)], check=True,
                               timeout=30)  # fmt: skip
        finally:
            stop.set()
            thread.join(5)
            proc.terminate()
        got: dict[int, list[int]] = {}
        while (msg := listener.recv(0.5)) is not None:
            if not msg.is_extended_id:
                got.setdefault(msg.arbitration_id, []).append(msg.data[0])
    proc.wait(10)
    assert {k: len(v) for k, v in got.items()} == {0x200 + run: 40 for run in range(RUNS)}
    assert got == {0x200 + run: list(range(40)) for run in range(RUNS)}
