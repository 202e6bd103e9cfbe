"""``hil campaign FILE.yaml --out DIR``: its options and what it prints (registered by :mod:`bench.cli`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TextIO

from bench.executor import DASK_FORMS, make_executor

from .spec import CampaignError

__all__ = ["add_parser", "campaign_main"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """The ``campaign`` subcommand's parser."""
    p = sub.add_parser(
        "campaign",
        help="many lockstep runs (matrix and/or draws) on a process pool or Dask, scored into one table",
    )
    p.add_argument("campaign", metavar="FILE.yaml", help="campaign file (see bench/campaign/spec.py)")
    p.add_argument("--out", required=True, metavar="DIR", help="results, parts and report (resumable)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: CPUs)")
    where.add_argument("--dask", metavar="SPEC", help=f"run on Dask: {DASK_FORMS}")
    p.add_argument("--retry-failed", action="store_true", help="run again the runs recorded as failed")
    p.add_argument("--no-report", action="store_true", help="only the results table, no report.md")
    p.add_argument("--report-only", action="store_true", help="only (re)write the report of DIR's results")
    return p


def campaign_main(args: argparse.Namespace, *, stdout: TextIO, progress: TextIO | None) -> int:
    """Run (or resume) the campaign and write its report; 0, also when some runs failed (they are in the
    table with their error).

    :raises CampaignError: a bad campaign file or directory; :raises ExecutorError: bad ``--workers``
        or ``--dask`` (both before any run).
    """
    from .report import write_report
    from .runner import plan, run_campaign

    runs = plan(args.campaign)
    out = Path(args.out)
    if args.report_only:
        if not (out / "campaign.json").is_file():
            raise CampaignError(f"--out {out}: no campaign results there (no campaign.json)")
        report = write_report(out, runs, args.campaign)
        stdout.write(f"report: {report}\n")
        return 0
    with make_executor(workers=args.workers, dask=args.dask) as executor:
        summary = run_campaign(args.campaign, out, executor=executor, retry_failed=args.retry_failed,
                               progress=progress, runs=runs)  # fmt: skip
    stdout.write(
        f"campaign {args.campaign}: {summary.total} runs, {summary.skipped} done before, {summary.ran} run "
        f"now on {summary.executor} in {summary.wall_s:.1f} s ({summary.runs_per_s:.2f} runs/s), "
        f"{summary.failed} failed\nresults: {summary.table}\n"
    )
    if not args.no_report:
        stdout.write(f"report: {write_report(out, runs, args.campaign)}\n")
    return 0
