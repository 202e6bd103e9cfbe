"""Per-frame cost of the bus path on the embedded hub, for the proposals in README (Performance).

Measured with the real hub (:class:`transport.hub.Hub`, in this process's thread) and python-can's
``socketcand`` client, CPU time of this process's sending/receiving thread and of the hub's thread per
frame (load on the machine moves CPU time much less than wall time):

- ``send_python_can``: ``SocketCanDaemonBus.send`` per frame (what a node's single sends do: text formatting,
  ``sendall`` and a ``TCP_QUICKACK`` ``setsockopt``, an eagerly formatted debug log line);
- ``send_sendall``: the same text, one ``sendall`` per frame on the same connection (no setsockopt);
- ``send_batched``: the same frames joined, one ``sendall`` per 64 frames (lockstep's flush batch);
- ``send_many``: :meth:`transport.ResilientBus.send_many` per 64 frames (what a lockstep flush of the
  engine node does: python-can's text per frame, joined, one write);
- ``recv_python_can``: ``SocketCanDaemonBus.recv(0.05)`` per frame on the receiving client
  (a ``select`` whenever its buffer is empty, ``recv(1024)``, a ``setsockopt``, parse);
- ``hub_per_frame`` for per-frame and for batched sends: the hub thread's CPU per frame forwarded
  (parse, format, and one ``send`` per receiver for what one read brought).

Usage: python benchmarks/bench_transport.py [--frames 20000] [--json]
"""

from __future__ import annotations

import argparse
import json
import logging
import threading
import time

import can

from transport import ResilientBus, hub_config
from transport.hub import Hub

FRAME = can.Message(arbitration_id=0x0CF00400, is_extended_id=True, data=bytes(range(8)))
BATCH = 64


def _thread_cpu(thread: threading.Thread) -> float:
    return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))  # type: ignore[arg-type]


def _raw_socket(bus: can.BusABC):
    """The TCP socket inside python-can's socketcand bus (to send the same text without its overhead)."""
    return bus._SocketCanDaemonBus__socket  # noqa: SLF001 - measuring python-can's own path


def _drain(rx: can.BusABC, n: int, out: dict) -> None:
    c0 = time.thread_time()
    got = 0
    while got < n:
        if rx.recv(0.05) is not None:
            got += 1
    out["recv_cpu_s"] = time.thread_time() - c0
    out["got"] = got


def _one(kind: str, frames: int) -> dict:
    hub = Hub(port=0).start()
    try:
        config = hub_config(hub.port)
        tx = can.Bus(**config, tcp_tune=True)
        resilient = ResilientBus(config) if kind == "send_many" else None
        rx = can.Bus(**config, tcp_tune=True)
        text = b"< send 0CF00400 8 0 1 2 3 4 5 6 7 >"
        sock = _raw_socket(tx)
        res: dict = {}
        reader = threading.Thread(target=_drain, args=(rx, frames, res))
        hub0 = _thread_cpu(hub._thread)  # noqa: SLF001
        reader.start()
        c0, w0 = time.thread_time(), time.perf_counter()
        if kind == "send_python_can":
            for _ in range(frames):
                tx.send(FRAME)
        elif kind == "send_sendall":
            for _ in range(frames):
                sock.sendall(text)
        elif resilient is not None:
            burst = [FRAME] * BATCH
            for _ in range(frames // BATCH):
                resilient.send_many(burst)
            resilient.send_many([FRAME] * (frames % BATCH))
        else:
            chunk = text * BATCH
            for _ in range(frames // BATCH):
                sock.sendall(chunk)
            sock.sendall(text * (frames % BATCH))
        send_cpu, send_wall = time.thread_time() - c0, time.perf_counter() - w0
        reader.join(60.0)
        hub_cpu = _thread_cpu(hub._thread) - hub0  # noqa: SLF001
        tx.shutdown()
        rx.shutdown()
        if resilient is not None:
            resilient.shutdown()
    finally:
        hub.stop()
    return {
        "send_us": round(send_cpu / frames * 1e6, 2),
        "send_wall_us": round(send_wall / frames * 1e6, 2),
        "recv_us": round(res["recv_cpu_s"] / frames * 1e6, 2),
        "hub_us": round(hub_cpu / frames * 1e6, 2),
        "received": res["got"],
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)  # as transport.open_bus does
    out: dict = {}
    for kind in ("send_python_can", "send_sendall", "send_batched", "send_many"):
        rows = [_one(kind, a.frames) for _ in range(a.repeats)]
        out[kind] = {k: sorted(r[k] for r in rows)[len(rows) // 2] for k in rows[0]}  # medians
    if a.json:
        print(json.dumps(out))
        return
    print(f"CPU microseconds per frame, median of {a.repeats} x {a.frames} frames (hub in this process):")
    for kind, r in out.items():
        print(
            f"  {kind:16s} sender {r['send_us']:6.2f} (wall {r['send_wall_us']:6.2f})  "
            f"receiver (python-can recv) {r['recv_us']:6.2f}  hub {r['hub_us']:6.2f}"
        )


if __name__ == "__main__":
    main()
