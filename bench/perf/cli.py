"""``hil bench``'s command line: its options, their checks, and the run that writes the JSON and the table.

The ``hil`` parser (:mod:`bench.cli`) adds these options with :func:`add_bench_arguments` and calls
:func:`run_bench_command`; a bad option is a :class:`BenchUsageError` (one line, exit code 2 there).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from common import sched
from common.sched import cpus


class BenchUsageError(ValueError):
    """A ``hil bench`` option this machine or the method does not allow; the text names the option."""


def add_bench_arguments(bench: argparse.ArgumentParser, engine_help: str) -> None:
    """The options of ``hil bench``."""
    bench.add_argument("--transport", choices=("hub", "vcan", "all"), default="all")
    bench.add_argument("--out", required=True, metavar="FILE.json", help="every repeat and every figure")
    bench.add_argument("--markdown", metavar="FILE.md", help="the figures table (default: --out with .md)")
    bench.add_argument("--engine", metavar="NAME|FILE", help=engine_help)
    bench.add_argument(
        "--quick", action="store_true", help="shorter repeats (about 3.5 minutes instead of 12)"
    )
    bench.add_argument(
        "--repeats", type=int, metavar="N", help="rounds, each figure's median over them (>= 5)"
    )
    bench.add_argument(
        "--affinity", type=cpus, metavar="CPUS", help="pin the bench and its nodes to these CPUs (e.g. 0,1)"
    )
    bench.add_argument(
        "--rt-priority", type=int, metavar="N",
        help="realtime runs under SCHED_FIFO priority N (the nodes; the hub N + 1; root or CAP_SYS_NICE)",
    )  # fmt: skip
    bench.add_argument(
        "--busy-poll", action="store_true",
        help="realtime runs: the controller polls its bus from 1 ms before each COMBUSTION frame "
        "(a few %% of a CPU; needs 2 CPUs)",
    )  # fmt: skip


def bench_command(args: argparse.Namespace) -> str:
    """The ``hil bench`` command line that produced a bench document (for its table's heading)."""
    words = ["hil bench", f"--transport {args.transport}"]
    words += ["--quick"] if args.quick else []
    words += [f"--repeats {args.repeats}"] if args.repeats is not None else []
    words += [f"--engine {args.engine}"] if args.engine else []
    words += [f"--affinity {','.join(map(str, args.affinity))}"] if args.affinity else []
    words += [f"--rt-priority {args.rt_priority}"] if args.rt_priority is not None else []
    words += ["--busy-poll"] if args.busy_poll else []
    return " ".join(words + [f"--out {args.out}"])


def check_scheduling(affinity: tuple[int, ...] | None, rt_priority: int | None) -> None:
    """The scheduling options this machine allows, checked before any run (:mod:`common.sched`).

    :raises BenchUsageError: a CPU this process may not use, a priority out of range or not permitted.
    """
    try:
        sched.check_scheduling(affinity, rt_priority)
    except sched.SchedulingError as exc:
        raise BenchUsageError(str(exc)) from None


def run_bench_command(args: argparse.Namespace) -> int:
    """``hil bench``: check the options, run every round, write ``--out`` (JSON) and the table.

    :raises BenchUsageError: a bad option (before any run).
    """
    from . import markdown, options_for, run_bench

    transports = ("hub", "vcan") if args.transport == "all" else (args.transport,)
    try:
        opts = options_for(
            quick=args.quick, transports=transports, repeats=args.repeats, engine_file=args.engine,
            affinity=args.affinity, rt_priority=args.rt_priority, busy_poll=args.busy_poll or None,
        )  # fmt: skip
    except ValueError as exc:
        raise BenchUsageError(str(exc)) from None
    check_scheduling(opts.affinity, opts.rt_priority)
    out = Path(args.out)
    table = Path(args.markdown) if args.markdown else out.with_suffix(".md")
    for path, option in ((out, "--out"), (table, "--markdown")):
        if not path.parent.is_dir():
            raise BenchUsageError(f"{option}: directory {path.parent} does not exist")
    doc = run_bench(opts, progress=sys.stderr, command=bench_command(args))
    out.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    text = markdown(doc)
    table.write_text(text, encoding="utf-8")
    sys.stdout.write(text)
    sys.stderr.write(f"hil bench: every repeat in {out}, the table in {table}\n")
    return 0
