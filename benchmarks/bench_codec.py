"""The codec's cost per frame: saturate + encode + decode of EEC1, COMBUSTION, SIM_TRUTH and AIRPATH.

Prints the CPU microseconds per frame (best of 5 batches). For a figure that load does not move, count
instructions with callgrind at two loop lengths and divide the difference by the frames between them:

    valgrind --tool=callgrind python benchmarks/bench_codec.py --rounds 100 --no-timing
    valgrind --tool=callgrind python benchmarks/bench_codec.py --rounds 2100 --no-timing
    # (Collected of the second - Collected of the first) / (2000 rounds x 4 frames) = instructions per frame

Usage: python benchmarks/bench_codec.py [--rounds 2000] [--no-timing]
"""

from __future__ import annotations

import argparse
import time

from dbc import Codec

FRAMES = (
    ("EEC1", {"EngineTorqueMode": 0, "DriversDemandEngPercentTorque": 35.2, "ActualEngPercentTorque": 35.2,
              "EngineSpeed": 1200.4, "SrcAddrssOfCtrllngDvcFrEngCtrl": 0x20}),
    ("COMBUSTION", {"Cylinder": 3, "Cycle": 77, "CA50": 8.13, "SOI": -5.2, "CA50Valid": 1, "SoiSource": 0}),
    ("SIM_TRUTH", {"Page": 0, "Cylinder": 3, "EGR": 0.25, "ResidualFraction": 0.04, "PIVC": 2.1,
                   "TIVC": 340.0}),
    ("AIRPATH", {"IntakeManifoldPressure": 210.0, "IntakeManifoldTemp": 320.0, "IntakeO2Fraction": 0.19,
                 "ExhaustO2Fraction": 0.1, "EquivalenceRatio": 0.7}),
)  # fmt: skip


def one_round(codec: Codec) -> None:
    """Every frame of :data:`FRAMES` once: clipped into the DBC's ranges, encoded, decoded."""
    for name, values in FRAMES:
        codec.decode(codec.encode(name, codec.saturate(name, values)))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=2000, help="rounds of the four frames per batch")
    ap.add_argument("--no-timing", action="store_true", help="one batch, no output (for callgrind)")
    a = ap.parse_args(argv)
    codec = Codec.default()
    if a.no_timing:
        for _ in range(a.rounds):
            one_round(codec)
        return
    best = float("inf")
    for _ in range(5):
        c0 = time.process_time()
        for _ in range(a.rounds):
            one_round(codec)
        best = min(best, (time.process_time() - c0) / (a.rounds * len(FRAMES)))
    print(f"saturate + encode + decode: {best * 1e6:.2f} us CPU per frame (best of 5 x {a.rounds} rounds)")


if __name__ == "__main__":
    main()
