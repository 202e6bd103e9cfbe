"""Controller processing time per COMBUSTION frame (decode, law, encode, send to an in-memory bus).

Feeds a synthetic engine stream (built with the codec) into ControllerNode.on_frame and times
each COMBUSTION frame's handling; prints one JSON line per law with p50/p99/max in ms.
Goal: p99 <= 0.2 ms. Usage: ``python benchmarks/bench_controller.py [--frames N]``.
"""

from __future__ import annotations

import argparse
import json
import time

import can

from common.stats import percentiles_ms
from controller.config import DEFAULT_FIRING_ORDER as FIRING_ORDER
from controller.model import load_model
from controller.node import ControllerNode
from controller.supervisor import ControllerConfig, LawName
from dbc import Codec

SPEED_RPM = 1200.0


class MemoryBus:
    def __init__(self) -> None:
        self.sent = 0

    def send(self, msg: can.Message) -> bool:
        self.sent += 1
        return True

    def recv(self, timeout: float | None = None) -> None:
        return None


def stream(codec: Codec, n_combustion: int) -> list[tuple[bool, can.Message]]:
    """(is_combustion, frame) in engine order: EEC1 and AIRPATH every slot, then COMBUSTION."""
    out = []
    for slot in range(n_combustion + 12):
        cylinder, cycle = FIRING_ORDER[slot % 6], slot // 6 + 1
        out.append((False, codec.encode("EEC1", {
            "EngineTorqueMode": 0, "DriversDemandEngPercentTorque": 20, "ActualEngPercentTorque": 20,
            "EngineSpeed": SPEED_RPM, "SrcAddrssOfCtrllngDvcFrEngCtrl": 0xF9})))  # fmt: skip
        out.append((False, codec.encode("AIRPATH", {
            "IntakeManifoldPressure": 150.0, "IntakeManifoldTemp": 300.0, "IntakeO2Fraction": 0.2,
            "ExhaustO2Fraction": 0.12, "EquivalenceRatio": 0.7})))  # fmt: skip
        ca50 = 8.0 + 0.5 * ((slot * 7919) % 11 - 5) / 5.0  # deterministic wobble around 8 CAD
        out.append((True, codec.encode("COMBUSTION", {
            "Cylinder": cylinder, "Cycle": cycle % 65536, "CA50": ca50, "SOI": -6.0,
            "CA50Valid": int(cycle >= 2), "SoiSource": 0})))  # fmt: skip
    return out


def bench(law: LawName, n_frames: int) -> dict:
    codec = Codec()
    frames = stream(codec, n_frames)
    node = ControllerNode(MemoryBus(), Codec(), load_model(), ControllerConfig(), law)
    clock = time.perf_counter
    times = []
    for is_combustion, msg in frames:
        t0 = clock()
        node.on_frame(msg)
        if is_combustion:
            times.append(clock() - t0)
    times = times[12:]  # cycles 1-2 send no commands
    stats = percentiles_ms(times)
    return {
        "bench": "controller_processing_per_combustion_frame",
        "law": law.value,
        "frames": len(times),
        "commands_sent": node.bus.sent // 2,
        "p50_ms": stats["p50"],
        "p99_ms": stats["p99"],
        "max_ms": stats["max"],
        "goal_p99_ms": 0.2,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6000, help="COMBUSTION frames per law (>= 5000)")
    parser.add_argument("--json", action="store_true", help="one JSON line with every law")
    args = parser.parse_args()
    results = [bench(law, args.frames) for law in LawName]
    if args.json:
        print(json.dumps({r["law"]: r for r in results}))
        return
    for result in results:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
