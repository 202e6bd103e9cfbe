"""Plant-only speed figure: N simulated seconds at 1200 rpm, 6 cylinders in firing order, air path between.

Usage: python benchmarks/bench_plant.py --seconds 20
"""

from __future__ import annotations

import argparse
import time

from emulator.plant import Engine, Targets, load_engine_config


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rpm", type=float, default=1200.0)
    a = ap.parse_args(argv)
    cfg = load_engine_config()
    eng = Engine(cfg, seed=0)
    eng.set_targets(Targets(speed_rpm=a.rpm, charge_temp_K=300, boost_bar=2.0, phi=0.7, egr=0.25))
    dt = 120.0 / a.rpm / 6.0  # 120 CAD between events
    n_events = int(a.seconds / dt)
    order = cfg.geometry.firing_order
    t0 = time.perf_counter()
    for k in range(n_events):
        eng.advance(dt)
        eng.combust(order[k % 6], -5.0, fueled=k >= 6)
    wall = time.perf_counter() - t0
    cycles = n_events / 6
    print(f"simulated {eng.time_s:.2f} s ({cycles:.0f} cycles, {n_events} events) in {wall:.3f} s wall")
    print(f"{eng.time_s / wall:.1f} simulated-s per wall-s; {cycles / wall:.0f} engine cycles per wall-s")


if __name__ == "__main__":
    main()
