"""Optional CPU affinity and realtime scheduling for a process, where the OS allows it.

A HIL bench runs its real-time nodes under a fixed-priority policy so that other work on the machine
(a logger, a flood source sharing the CPU, a compiler) cannot delay a frame: ``--rt-priority N`` puts
the process under ``SCHED_FIFO`` priority N (Linux; root or ``CAP_SYS_NICE``), ``--affinity 1`` pins it
to CPU 1. Both are checked before any bus opens; a bad value or a missing permission is one line.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence


class SchedulingError(ValueError):
    """A scheduling option this machine does not allow; the text names the option."""


def cpus(text: str) -> tuple[int, ...]:
    """``--affinity``: CPU numbers, comma separated (``0`` or ``0,1``)."""
    try:
        found = tuple(sorted({int(part) for part in text.split(",")}))
    except ValueError:
        found = ()
    if not found or min(found) < 0:
        raise argparse.ArgumentTypeError(f"expected CPU numbers like 0 or 0,1, but got {text!r}")
    return found


def usable_cpus(affinity: Sequence[int] | None = None) -> int:
    """How many CPUs this process may run on: ``affinity`` (an ``--affinity`` value) if given, else its
    CPU mask (the machine's CPU count where the OS keeps no masks)."""
    if affinity is not None:
        return len(set(affinity))
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def add_scheduling_arguments(parser: argparse.ArgumentParser, who: str = "this process") -> None:
    """``--affinity CPUS`` and ``--rt-priority N``."""
    parser.add_argument(
        "--affinity", type=cpus, metavar="CPUS", help=f"pin {who} to these CPUs (e.g. 1 or 0,1)"
    )
    parser.add_argument(
        "--rt-priority", type=int, metavar="N",
        help=f"run {who} under SCHED_FIFO priority N (1..99; needs root or CAP_SYS_NICE)",
    )  # fmt: skip


def check_scheduling(affinity: Sequence[int] | None, rt_priority: int | None) -> None:
    """The scheduling options this machine allows (changes nothing).

    :raises SchedulingError: a CPU this process may not use, a priority out of range or not permitted.
    """
    if affinity is not None:
        allowed = sorted(os.sched_getaffinity(0))
        if not set(affinity) <= set(allowed):
            raise SchedulingError(f"--affinity: expected CPUs of {allowed}, but got {list(affinity)}")
    if rt_priority is not None:
        lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
        if not lo <= rt_priority <= hi:
            raise SchedulingError(f"--rt-priority: expected {lo}..{hi}, but got {rt_priority}")
        try:
            param = os.sched_getparam(0)
            policy = os.sched_getscheduler(0)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            os.sched_setscheduler(0, policy, param)
        except PermissionError:
            raise SchedulingError(
                "--rt-priority: SCHED_FIFO is not permitted here (needs root or CAP_SYS_NICE)"
            ) from None


def apply_scheduling(affinity: Sequence[int] | None, rt_priority: int | None) -> None:
    """Pin this process to ``affinity`` and put it under ``SCHED_FIFO`` ``rt_priority`` (each if given;
    check them first with :func:`check_scheduling`)."""
    if affinity is not None:
        os.sched_setaffinity(0, set(affinity))
    if rt_priority is not None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
