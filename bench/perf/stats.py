"""The statistics of ``hil bench``: repeats -> median with min and max, ratios to a reference, load.

A *figure* is measured once per round, between two repeats of the reference operations (see
:mod:`bench.perf.reference`, ``bracketed``), so every repeat carries its own ratio, taken against the
machine's speed around it, and a figure's ratio is the median of its per-round ratios: a machine whose
speed moves within a round (this VM's: two levels 1.7x apart) moves a figure and its reference together.

The reference operation's *CPU* time is the divisor: it stands for the machine's speed, and unlike its wall
time it does not follow the load of the moment (measured: a reference's wall time moved 7-73 us between
rounds on a shared VM, its CPU time 7-11 us), so a ratio adds no noise of its own to a figure.

Ratios are costs in reference operations: a time-like figure (latency, lateness, ms) divided by the
reference operation's time; a rate-like figure (x real time, runs per second) as its wall time per unit
(1 / rate: wall seconds per simulated second, per run) divided by the reference operation's time. Both are
numbers of reference operations, lower is better, and about the same on a machine twice as fast.
"""

from __future__ import annotations

import os
import resource
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

Kind = Literal["time_ms", "rate"]

#: The fewest repeats a figure is made of (``hil bench --repeats`` refuses fewer).
MIN_REPEATS = 5


def summarise(values: Sequence[float | None]) -> dict[str, Any]:
    """Median, min and max of the repeats that produced a value (``None``: that repeat had none, e.g.
    no sample); ``n`` counts the values, ``repeats`` keeps them all in order.

    >>> summarise([3.0, 1.0, None, 2.0])["median"]
    2.0
    """
    got = [float(v) for v in values if v is not None]
    if not got:
        return {"median": None, "min": None, "max": None, "n": 0, "repeats": list(values)}
    return {
        "median": statistics.median(got),
        "min": min(got),
        "max": max(got),
        "n": len(got),
        "repeats": list(values),
    }


def cost_in_reference_ops(value: float | None, kind: Kind, reference_us: float | None) -> float | None:
    """A figure as a number of reference operations (see the module docstring).

    :param value: the figure: milliseconds for ``time_ms``; per wall second (x real time, runs/s) for
        ``rate``.
    :param reference_us: the reference operation's CPU time around the same repeat (else in the same
        round), microseconds.
    """
    if value is None or reference_us is None or reference_us <= 0.0:
        return None
    if kind == "time_ms":
        return value * 1e3 / reference_us
    if value <= 0.0:
        return None
    return 1e6 / value / reference_us


def meets(value: float | None, goal: float | None, op: str) -> bool | None:
    """Whether a median meets its goal (``op`` "<=" or ">="); ``None`` without a value or a goal."""
    if value is None or goal is None:
        return None
    return value <= goal if op == "<=" else value >= goal


@dataclass
class Meter:
    """Wall, this process's CPU and its waited-for children's CPU over a stretch, and the load before and
    after (1-minute load average; the CPU count is in the machine record).

    Children's CPU (``resource.RUSAGE_CHILDREN``) counts only processes that ended and were waited for,
    i.e. the nodes of the runs inside the stretch.
    """

    wall0: float = 0.0
    cpu0: float = 0.0
    children0: float = 0.0
    load0: float = 0.0

    def __enter__(self) -> Meter:
        self.wall0 = time.perf_counter()
        self.cpu0 = time.process_time()
        self.children0 = _children_cpu_s()
        self.load0 = os.getloadavg()[0]
        return self

    def __exit__(self, *exc: object) -> None:
        self.record = {
            "wall_s": round(time.perf_counter() - self.wall0, 4),
            "cpu_s": round(time.process_time() - self.cpu0, 4),
            "children_cpu_s": round(_children_cpu_s() - self.children0, 4),
            "load1_before": round(self.load0, 2),
            "load1_after": round(os.getloadavg()[0], 2),
        }


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def load_now() -> dict[str, Any]:
    """The machine's load: 1/5/15-minute load averages and the CPU count."""
    one, five, fifteen = os.getloadavg()
    return {
        "load1": round(one, 2),
        "load5": round(five, 2),
        "load15": round(fifteen, 2),
        "cpus": os.cpu_count(),
    }
