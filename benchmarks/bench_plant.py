"""Plant-only speed figures: N simulated seconds at 1200 rpm, 6 cylinders in firing order, air path between.

Reports the simulated seconds per wall second (and per CPU second of this process, which other load on the
machine moves much less), engine cycles per wall second, the per-call median/p99 of
``Engine.combust()`` in microseconds, the air path cost per simulated second (ms wall per simulated s),
a second pass with the split of each event (air path, gas exchange, closed cycle, bookkeeping: per-event
medians and ms per simulated second), and a micro-benchmark of ``combust()`` / ``CylinderModel.cycle()`` at
a frozen operating point.

The split's parts: ``airpath`` (the mean-value air path between events, ``Engine.advance``), ``gas_exchange``
(EVO -> IVC, valve flows and the exhaust-branch pulses), ``combustion`` (the closed cycle IVC -> EVO: ignition
delay, heat release, wall heat, ``CylinderModel.cycle``) and ``bookkeeping`` (the rest of ``combust()``: wall
temperatures, residuals, sensors, the result).

Usage: python benchmarks/bench_plant.py --seconds 20 [--split-seconds S] [--micro 5000] [--no-split] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from emulator.plant import Engine, Targets, load_engine_config


def _pct(us: np.ndarray) -> str:
    """Median / p99 of per-call times in microseconds, formatted."""
    return f"median {np.median(us):7.1f} us, p99 {np.percentile(us, 99):7.1f} us"


def _warm_up(cfg, rpm: float) -> None:
    """Two engine cycles on a throw-away engine, so that loading the compiled kernels (numba's cache) and
    first-call costs stay out of the timed loop."""
    eng = Engine(cfg, seed=0)
    eng.set_targets(Targets(speed_rpm=rpm, charge_temp_K=300, boost_bar=2.0, phi=0.7, egr=0.25))
    n_cyl = cfg.geometry.n_cyl
    for k in range(2 * n_cyl):
        eng.advance(720.0 / n_cyl / (6.0 * rpm))
        eng.combust(cfg.geometry.firing_order[k % n_cyl], -5.0, fueled=k >= n_cyl)


def run_sim(seconds: float, rpm: float, quiet: bool = False) -> dict:
    """Closed simulation: air path advanced between combustion events, 6 cylinders in firing order.

    Parameters
    ----------
    seconds : float
        Simulated time, s.
    rpm : float
        Engine speed, rpm.
    """
    cfg = load_engine_config()
    _warm_up(cfg, rpm)
    eng = Engine(cfg, seed=0)
    eng.set_targets(Targets(speed_rpm=rpm, charge_temp_K=300, boost_bar=2.0, phi=0.7, egr=0.25))
    n_cyl = cfg.geometry.n_cyl
    dt = 720.0 / n_cyl / (6.0 * rpm)  # s between events (720 CAD / n_cyl)
    n_events = int(round(seconds / dt))
    order = cfg.geometry.firing_order
    t_air = np.empty(n_events)
    t_comb = np.empty(n_events)
    pc = time.perf_counter
    t0 = pc()
    c0 = time.process_time()
    for k in range(n_events):
        a = pc()
        eng.advance(dt)
        b = pc()
        eng.combust(order[k % n_cyl], -5.0, fueled=k >= n_cyl)
        t_comb[k] = pc() - b
        t_air[k] = b - a
    wall = pc() - t0
    cpu = time.process_time() - c0
    cycles = n_events / n_cyl
    fired = t_comb[n_cyl:] * 1e6
    air_ms_per_s = t_air.sum() / eng.time_s * 1e3
    comb_ms_per_s = t_comb.sum() / eng.time_s * 1e3
    ev_per_s = n_events / eng.time_s
    med_ms = (np.median(t_comb[n_cyl:]) + np.median(t_air)) * ev_per_s * 1e3
    figures = {
        "bench": "plant_only",
        "speed_rpm": rpm,
        "sim_s": round(eng.time_s, 3),
        "wall_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "speedup": round(eng.time_s / wall, 1),
        "speedup_cpu": round(eng.time_s / cpu, 1) if cpu > 0 else None,
        "engine_cycles_per_s": round(cycles / wall, 1),
        "combust_us_median": round(float(np.median(fired)), 1),
        "combust_us_p99": round(float(np.percentile(fired, 99)), 1),
        "combustion_ms_per_sim_s": round(comb_ms_per_s, 2),
        "airpath_ms_per_sim_s": round(air_ms_per_s, 2),
        "speedup_from_medians": round(1e3 / med_ms, 1),
        "goal_speedup": 200.0,
    }
    if quiet:
        return figures
    print(
        f"simulated {eng.time_s:.2f} s at {rpm:.0f} rpm ({cycles:.0f} cycles, {n_events} events) "
        f"in {wall:.3f} s wall"
    )
    print(f"  {eng.time_s / wall:8.1f} simulated-s per wall-s")
    if cpu > 0:
        cpu_ms = cpu / eng.time_s * 1e3
        print(f"  {eng.time_s / cpu:8.1f} simulated-s per CPU-s of this process "
              f"(goal 200: {cpu_ms:.2f} ms of CPU per simulated s, <= 5 ms)")
    print(f"  {cycles / wall:8.0f} engine cycles per wall-s")
    print(f"  combust() per call (fired): {_pct(fired)}")
    print(f"  combust() cost per simulated s: {comb_ms_per_s:7.2f} ms ({n_events / eng.time_s:.0f} events/s)")
    print(f"  air path (advance) cost per simulated s: {air_ms_per_s:7.2f} ms")
    budget = 1e3 / 200.0
    print(
        f"  total {comb_ms_per_s + air_ms_per_s:.2f} ms per simulated s "
        f"(200x real time needs <= {budget:.0f} ms)"
    )
    print(
        f"  from per-call medians (robust to scheduler spikes): {med_ms:.2f} ms per simulated s "
        f"-> {1e3 / med_ms:.0f}x real time"
    )
    return figures


#: The split pass's chunk, simulated s: its per-event cost is the mean over chunks of each chunk's median.
SPLIT_CHUNK_S = 10.0


def phase_mean(per_event: np.ndarray, chunk: int) -> np.ndarray:
    """Per-event cost of a timed pass: the median of each chunk of ``chunk`` consecutive events (a
    scheduler spike stays out), then the mean over the chunks, per column.

    Why not one median over the whole pass: on a shared VM this plant's speed moves between levels up
    to 1.5x apart from one second to the next (``hil bench`` issue 19, README Timing); a median over
    the pass then reports whichever level held most of it, so two runs disagree by the whole 1.5x,
    while the mean of the chunks' medians is the pass's average, whatever the mix. A pass shorter than
    two chunks is one chunk.

    :raises ValueError: an empty pass.
    """
    if per_event.shape[0] == 0:
        raise ValueError("phase_mean: a pass without events (split pass too short)")
    n = max(1, per_event.shape[0] // chunk)
    size = per_event.shape[0] // n
    return np.mean(
        [np.median(per_event[i * size:(i + 1) * size], axis=0) for i in range(n)], axis=0
    )  # fmt: skip


def run_split(seconds: float, rpm: float, quiet: bool = False) -> dict:
    """The closed simulation of :func:`run_sim` with the parts of ``combust()`` timed separately.

    ``GasExchangeModel.run`` / ``branch_pressure`` and ``CylinderModel.cycle`` are wrapped (per instance, a
    few 0.1 us of wrapper overhead each) so the split is reported in its own pass; per-event costs (fired
    events, :func:`phase_mean` over chunks of :data:`SPLIT_CHUNK_S`) and the cost per simulated second
    they imply (per-event cost x events per second).
    """
    cfg = load_engine_config()
    eng = Engine(cfg, seed=0)
    eng.set_targets(Targets(speed_rpm=rpm, charge_temp_K=300, boost_bar=2.0, phi=0.7, egr=0.25))
    n_cyl = cfg.geometry.n_cyl
    dt = 720.0 / n_cyl / (6.0 * rpm)
    n_events = int(round(seconds / dt))
    order = cfg.geometry.firing_order
    pc = time.perf_counter
    acc = {"gx_run": 0.0, "branch": 0.0, "cycle": 0.0}

    def timed(key, f):
        def w(*a):
            t = pc()
            r = f(*a)
            acc[key] += pc() - t
            return r

        return w

    eng.gx.run = timed("gx_run", eng.gx.run)
    eng.gx.branch_pressure = timed("branch", eng.gx.branch_pressure)
    eng.cyl.cycle = timed("cycle", eng.cyl.cycle)
    rows = np.empty((n_events, 5))
    for k in range(n_events):
        for key in acc:
            acc[key] = 0.0
        a = pc()
        eng.advance(dt)
        b = pc()
        eng.combust(order[k % n_cyl], -5.0, fueled=k >= n_cyl)
        e = pc()
        rows[k] = (b - a, e - b, acc["gx_run"], acc["branch"], acc["cycle"])
    ev_per_s = n_events / eng.time_s
    med = phase_mean(rows[n_cyl:], max(1, int(round(SPLIT_CHUNK_S / dt)))) * 1e6
    parts = {
        "airpath": med[0],
        "gas_exchange": med[2] + med[3],
        "combustion": med[4],
        "bookkeeping": med[1] - med[2] - med[3] - med[4],
        "combust": med[1],
    }
    figures = {f"{k}_us_per_event": round(float(v), 1) for k, v in parts.items()}
    figures.update({f"{k}_ms_per_sim_s": round(float(v) * ev_per_s * 1e-3, 2) for k, v in parts.items()})
    figures["branch_pressure_us_per_event"] = round(float(med[3]), 1)
    if not quiet:
        print(
            f"split per event (mean of {SPLIT_CHUNK_S:g} s chunks' medians, fired events, "
            f"{ev_per_s:.0f} events/s):"
        )
        for k, v in parts.items():
            print(f"  {k:13s} {v:7.1f} us/event  {v * ev_per_s * 1e-3:6.2f} ms per simulated s")
        print(
            f"  (gas exchange = run {med[2]:.1f} us + branch pressure {med[3]:.1f} us; "
            f"airpath + combust {(med[0] + med[1]) * ev_per_s * 1e-3:.2f} ms per simulated s)"
        )
    return figures


def run_micro(n_calls: int, rpm: float) -> None:
    """Repeated combust() / cycle() at one frozen, settled operating point (no air-path advance).

    Parameters
    ----------
    n_calls : int
        Timed calls per measurement (after 10 % warm-up).
    rpm : float
        Engine speed, rpm.
    """
    cfg = load_engine_config()
    eng = Engine(cfg, seed=0)
    eng.set_targets(Targets(speed_rpm=rpm, charge_temp_K=300, boost_bar=2.0, phi=0.7, egr=0.25))
    for c in range(1, cfg.geometry.n_cyl + 1):
        eng.combust(c, -5.0, True)
    eng.advance(8.0)
    pc = time.perf_counter
    warm = max(1, n_calls // 10)
    socs = np.linspace(-10.0, 0.0, 97)

    ts = np.empty(n_calls + warm)
    for i in range(ts.size):
        s = float(socs[i % socs.size])
        a = pc()
        eng.combust(1 + i % 6, s, True)
        ts[i] = pc() - a
    print(f"micro combust() (fired, SOI -10..0): {_pct(ts[warm:] * 1e6)}")

    cyl = eng.cyl
    p_ivc, t_ivc, n, phi, x_o2, t_wall = 2.11e5, 340.0, rpm, 0.728, 0.1766, 450.0
    m_f = 1.784e-4
    for label, mf in (("fired", m_f), ("motored", 0.0)):
        for i in range(ts.size):
            s = float(socs[i % socs.size])
            a = pc()
            cyl.cycle(p_ivc, t_ivc, n, phi, x_o2, s, mf, t_wall)
            ts[i] = pc() - a
        print(f"micro CylinderModel.cycle() ({label}): {_pct(ts[warm:] * 1e6)}")


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds (default 20)")
    ap.add_argument(
        "--split-seconds",
        type=float,
        default=None,
        help="simulated seconds of the split pass (default: --seconds)",
    )
    ap.add_argument("--rpm", type=float, default=1200.0, help="engine speed, rpm (default 1200)")
    ap.add_argument("--micro", type=int, default=5000, help="micro-benchmark calls (0 = skip)")
    ap.add_argument("--json", action="store_true", help="print only one JSON line of figures")
    ap.add_argument("--no-split", action="store_true", help="skip the timed split pass (run_split)")
    a = ap.parse_args(argv)
    figures = run_sim(a.seconds, a.rpm, quiet=a.json)
    if not a.no_split:
        split_s = a.seconds if a.split_seconds is None else a.split_seconds
        figures.update(run_split(split_s, a.rpm, quiet=a.json))
    if a.json:
        print(json.dumps(figures))
        return
    if a.micro > 0:
        run_micro(a.micro, a.rpm)


if __name__ == "__main__":
    main()
