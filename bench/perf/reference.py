"""Reference operations measured in every round of ``hil bench``, so that figures compare across machines.

- ``virtual_bus``: python-can's ``virtual`` interface, one ``send`` on one end and one ``recv`` on the
  other (two ``can.Bus`` objects on a private channel): the Python cost of moving a frame through
  python-can with no operating system in the path.
- ``cantools_codec``: cantools' ``encode_message`` + ``decode_message`` of the DBC's EEC1 frame (the
  library's own codec, not ours): the cost of a scaled-signal pack and unpack in pure Python.

Each is timed in batches until a repeat has run for at least ``seconds``; a repeat's figure is the mean
time of one operation in microseconds (wall), with its CPU time alongside.

Besides the round's own repeat, :func:`bracketed` measures both operations right before and right after
each measurement: this VM's speed moves between two levels 1.7x apart within a round (the reference's
CPU time in one run: 6.5-7.7 or 10.6-12.7 us), so a figure's ratio is taken against the machine's speed
of the moment it was measured, not that of the round's start.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Callable
from typing import Any, TypeVar

import can
import cantools

from dbc import Codec

#: What a figure's ratio is taken against: the bus figures against the virtual bus, the computing ones
#: (plant, in-process runs, campaigns) against the codec.
REFERENCES = ("virtual_bus", "cantools_codec")
_BATCH = 500
_channels = itertools.count()

_EEC1 = {
    "EngineTorqueMode": 0,
    "DriversDemandEngPercentTorque": 35.0,
    "ActualEngPercentTorque": 35.0,
    "EngineSpeed": 1200.0,
    "SrcAddrssOfCtrllngDvcFrEngCtrl": 0x20,
}


def _timed(op: Callable[[], None], seconds: float) -> dict[str, Any]:
    """Run ``op`` in batches until ``seconds`` of wall time; mean wall and CPU time per call, us."""
    n = 0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while True:
        for _ in range(_BATCH):
            op()
        n += _BATCH
        wall = time.perf_counter() - wall0
        if wall >= seconds:
            break
    cpu = time.process_time() - cpu0
    return {
        "us": round(wall / n * 1e6, 4),
        "cpu_us": round(cpu / n * 1e6, 4),
        "ops": n,
        "wall_s": round(wall, 4),
    }


def virtual_bus(seconds: float) -> dict[str, Any]:
    """python-can virtual bus: send on one end, receive on the other; per frame."""
    channel = f"hil-bench-reference-{next(_channels)}"
    tx = can.Bus(interface="virtual", channel=channel)
    rx = can.Bus(interface="virtual", channel=channel)
    msg = can.Message(arbitration_id=0x0CF00400, is_extended_id=True, data=bytes(range(8)))
    try:

        def op() -> None:
            tx.send(msg)
            if rx.recv(0.0) is None:
                raise RuntimeError("virtual bus: a sent frame did not arrive")

        return _timed(op, seconds)
    finally:
        tx.shutdown()
        rx.shutdown()


@functools.cache
def _eec1() -> Any:
    """cantools' EEC1 message from the project's DBC, loaded once (about 50 ms; measured twice around
    every measurement of a round)."""
    return cantools.database.load_file(str(Codec.default().path)).get_message_by_name("EEC1")


def cantools_codec(seconds: float) -> dict[str, Any]:
    """cantools encode + decode of EEC1 from the project's DBC (cantools' own code path)."""
    message = _eec1()

    def op() -> None:
        message.decode(message.encode(_EEC1))

    return _timed(op, seconds)


def measure(seconds: float) -> dict[str, dict[str, Any]]:
    """One repeat of every reference operation."""
    return {"virtual_bus": virtual_bus(seconds), "cantools_codec": cantools_codec(seconds)}


R = TypeVar("R", bound=dict)


def bracketed(seconds: float, measurement: Callable[..., R], *args: Any) -> R:
    """``measurement(*args)`` (it returns its record) between two repeats of every reference operation
    of ``seconds`` each; the record gains ``reference``: per operation, the CPU us per call ``before``,
    ``after`` and their mean ``cpu_us`` (what the figure's ratio is taken against)."""
    before = measure(seconds)
    record = measurement(*args)
    after = measure(seconds)
    record["reference"] = {
        name: {
            "cpu_us": round((before[name]["cpu_us"] + after[name]["cpu_us"]) / 2.0, 4),
            "before": before[name]["cpu_us"],
            "after": after[name]["cpu_us"],
        }
        for name in REFERENCES
    }
    return record
