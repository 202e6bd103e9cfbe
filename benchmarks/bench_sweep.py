"""Calibration sweep speed and steady-state check.

Times a full ``run_sweep`` (default 288 points, all cores) into a temporary directory and prints the
wall time and points per second. ``--check-settling`` also runs the corners of Table 2 that settle
slowest (low and high speed/boost/EGR) for the sweep's default duration and for a long reference
duration, and prints how far the window means of the default run are from the reference (CA50 and
SOC in CAD, T_IVC in K, P_im in kPa) -- the evidence for the chosen ``DURATION_S``.

Usage: python benchmarks/bench_sweep.py [--points 288] [--workers N] [--duration S] [--check-settling]
"""

from __future__ import annotations

import argparse
import itertools
import os
import tempfile
import time

from bench.calibration import sweep as S
from bench.calibration.design import RANGES


def bench(points: int, workers: int | None, duration_s: float) -> None:
    """Time one sweep of ``points`` operating points (s of wall time, points/s)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        S.run_sweep(points, tmp, seed=0, workers=workers, duration_s=duration_s)
        wall = time.perf_counter() - t0
    n = workers or os.cpu_count()
    print(
        f"sweep: {points} points x {duration_s:g} s simulated on {n} workers: {wall:.1f} s wall, "
        f"{points / wall:.2f} points/s ({points * duration_s / wall:.0f} simulated s per wall s)"
    )


def check_settling(duration_s: float, reference_s: float) -> None:
    """Compare the window means at ``duration_s`` with those at ``reference_s`` at Table 2 corners."""
    ranges = {k: (lo, hi) for k, lo, hi, _ in RANGES}
    worst = {"ca50_cad": 0.0, "soc_cad": 0.0, "t_ivc_K_true": 0.0, "p_im_kpa": 0.0}
    corners = itertools.product(*(ranges[k] for k in ("speed_rpm", "boost_bar", "egr")))
    for index, (n, p, e) in enumerate(corners):
        point = {
            "speed_rpm": n, "charge_temp_K": ranges["charge_temp_K"][1], "boost_bar": p,
            "phi": 0.9 if e > 0 else 0.5, "egr": e, "soi_cad": -5.0,
        }  # fmt: skip
        short = S.run_point(index, point, duration_s=duration_s, window_s=S.WINDOW_S)
        long = S.run_point(index, point, duration_s=reference_s, window_s=S.WINDOW_S)
        for a, b in zip(short, long, strict=True):
            for key in worst:
                worst[key] = max(worst[key], abs(getattr(a, key) - getattr(b, key)))
        print(f"corner N={n:g} P={p:g} EGR={e:g}: CA50 {short[0].ca50_cad:.3f} vs {long[0].ca50_cad:.3f}")
    print(f"settling: worst |{duration_s:g} s - {reference_s:g} s| window means: " +
          ", ".join(f"{k} {v:.3f}" for k, v in worst.items()))  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--points", type=int, default=288)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--duration", type=float, default=S.DURATION_S)
    p.add_argument("--check-settling", action="store_true")
    p.add_argument("--reference", type=float, default=30.0, help="reference duration, s")
    args = p.parse_args()
    if args.check_settling:
        check_settling(args.duration, args.reference)
    bench(args.points, args.workers, args.duration)


if __name__ == "__main__":
    main()
