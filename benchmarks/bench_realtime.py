"""Realtime runs of both nodes over the embedded hub at one speed, for A/B comparisons of the realtime
path (README, Timing: the loop latency and lateness changes of issue 19), and the timer wake-up of this
machine that bounds them.

Each run is what one of ``hil bench``'s realtime repeats is (:func:`bench.perf.runs.bus_run`: the steady
point at ``--rpm``, the adaptive law); the figures are printed per run, and with ``--json`` as one line.
``--wakeup`` instead measures how late a ``select`` with a timeout returns (2000 waits of 2 ms on a
socket that never becomes readable), under the same policy: the floor of any sleeping wait.

Usage: python benchmarks/bench_realtime.py [--rpm 1200] [--runs 3] [--seconds 6] [--rt-priority 20]
       [--busy-poll] [--json] | --wakeup [--rt-priority 20]
"""

from __future__ import annotations

import argparse
import json
import os
import select
import shutil
import socket
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.perf import fifo, runs  # noqa: E402
from common.config import bounds_of  # noqa: E402
from common.sched import SchedulingError, check_scheduling  # noqa: E402
from emulator.scenario import SetpointEntry  # noqa: E402
from transport import hub_config  # noqa: E402
from transport.hub import Hub  # noqa: E402

WAKEUPS = 2000  #: ``--wakeup``: timed waits measured
WAKEUP_WAIT_S = 0.002  #: ``--wakeup``: each wait's timeout, s


def wakeup_overshoot_us(priority: int | None) -> dict[str, float]:
    """How late ``select`` returns after its timeout, us: p50, p99, max of :data:`WAKEUPS` waits."""
    if priority is not None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    quiet, _other = socket.socketpair()
    late = []
    for _ in range(WAKEUPS):
        deadline = time.perf_counter() + WAKEUP_WAIT_S
        select.select([quiet], [], [], deadline - time.perf_counter())
        late.append(time.perf_counter() - deadline)
    late.sort()
    n = len(late)
    return {q: round(late[i] * 1e6, 1) for q, i in (("p50", n // 2), ("p99", int(0.99 * n)), ("max", n - 1))}


def realtime_runs(
    rpm: float, count: int, seconds: float, priority: int | None, busy_poll: bool
) -> list[dict]:
    """``count`` realtime runs over one embedded hub: each run's figures (ms) and the controller's
    processing time per COMBUSTION frame."""
    work = Path(tempfile.mkdtemp(prefix="bench-realtime-"))
    hub = Hub(port=0).start()
    out = []
    try:
        with fifo(priority, hub):
            for k in range(count):
                scenario = runs.steady_scenario(work, rpm, seconds)
                args = ("--busy-poll",) if busy_poll else ()
                r = runs.bus_run(
                    scenario, work / f"rt-{k}", "realtime", hub_config(hub.port), hub, None, args
                )
                out.append(
                    {**runs.realtime_figures(r), "controller_processing_ms": r["controller"]["processing_ms"]}
                )
    finally:
        hub.stop()
        shutil.rmtree(work, ignore_errors=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rpm", type=float, default=1200.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=6.0, help="wall (= simulated) seconds per run")
    parser.add_argument("--rt-priority", type=int, metavar="N", help="SCHED_FIFO N for the nodes (hub N + 1)")
    parser.add_argument("--busy-poll", action="store_true", help="the controller with --busy-poll")
    parser.add_argument("--wakeup", action="store_true", help="measure select's wake-up lateness instead")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    speed = bounds_of(SetpointEntry, "speed_rpm")  # the scenario format's range, not a second copy
    assert speed is not None
    if not speed.contains(args.rpm):
        parser.error(f"--rpm: expected {speed.describe()}, but got {args.rpm:g}")
    if args.runs < 1 or args.seconds <= 0:
        parser.error("expected --runs >= 1 and --seconds > 0")
    try:
        check_scheduling(None, args.rt_priority)
    except SchedulingError as exc:
        parser.error(str(exc))
    if args.wakeup:
        result: object = wakeup_overshoot_us(args.rt_priority)
        print(f"select wakes late by (us): {result}")
    else:
        result = realtime_runs(args.rpm, args.runs, args.seconds, args.rt_priority, args.busy_poll)
        for row in result:
            figures = " ".join(
                f"{k[:-3]}={v:.3f}" for k, v in row.items() if k.endswith("_ms") and isinstance(v, float)
            )
            print(figures, "controller processing ms", row["controller_processing_ms"])
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
