"""Running a campaign: every planned run as one job on an executor, its rows stored as it finishes.

A job (:func:`run_job`, on any worker) writes the run's files into a fresh temporary directory, runs
both real nodes in lockstep in its process on an in-memory bus (:func:`bench.inprocess.run_in_process`,
no OS process per run), scores the bus log with the bench's score (:func:`bench.score.score`) and
returns the score's per-phase per-cylinder rows, each with the cylinder's whole-run scores
(``whole_run_err_std``, and :func:`bench.cycle_score.cycle_score`'s as ``cycle_*``); nothing of it
stays on the worker. The campaign (:func:`run_campaign`, here) plans the runs
(:mod:`bench.campaign.spec`), skips those already in the directory, hands the rest to the executor
(:mod:`bench.executor`) and writes each result as it comes (:mod:`bench.campaign.results`). A failed
run is stored with its one-line error; it never stops the campaign. Ctrl-C stops the campaign:
finished runs stay, and the same command resumes it.
"""

from __future__ import annotations

import json
import shlex
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from bench.executor import Executor, LocalPool
from common.failure import one_line
from common.progress import Progress

from .results import ResultStore, has_pyarrow
from .spec import CampaignError, RunParams, load_campaign, plan_runs

__all__ = ["CampaignSummary", "reproduce_command", "run_campaign", "run_job"]

_FORMAT_VERSION = 1


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """Run one campaign run (:meth:`RunParams.job`) in this process; ``{"rows": [...], "wall_s": s}``
    or ``{"error": "one line", "wall_s": s}``. Never raises for a failing run (only Ctrl-C passes)."""
    from bench.cycle_score import cycle_score
    from bench.inprocess import run_in_process
    from bench.nodes import RunSpec
    from bench.score import load_run, score
    from controller.model import load_model

    start = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="hil-campaign-") as tmp:
            directory = Path(tmp)
            (directory / "run").mkdir()
            for name, text in job["files"].items():
                (directory / name).write_text(text, encoding="utf-8")
            engine = job["engine"]
            model = str(directory / "model.yaml") if "model.yaml" in job["files"] else None
            spec = RunSpec(
                directory / "scenario.yaml", job["law"], directory / "run",
                engine_file=str(directory / engine) if engine == "engine.yaml" else engine,
                model_file=model, seed=job["seed"], duration_s=job["duration_s"],
            )  # fmt: skip
            run_in_process(spec)
            data = load_run(spec.log, model=load_model(model))
            doc = score(data, job["scenario"], job["law"])
            whole_cycle = cycle_score(data)
    except Exception as exc:  # a failing run is a result, not the campaign's end
        return {"error": f"{type(exc).__name__}: {one_line(exc)}", "wall_s": time.perf_counter() - start}
    whole = doc["summary"].get("whole_run_err_std", {})
    rows = []
    for row in doc["rows"]:
        cyl = str(row.get("cylinder"))
        cycle = {f"cycle_{k}": v for k, v in whole_cycle.get(cyl, {}).items() if k != "worst_t_s"}
        rows.append({**row, "whole_run_err_std": whole.get(cyl), **cycle})
    return {"rows": rows, "wall_s": time.perf_counter() - start}


@dataclass(frozen=True)
class CampaignSummary:
    """What one ``hil campaign`` session did: runs in the plan, already done before, run now, failed
    (of all), wall seconds of this session, and the results table."""

    total: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    table: Path
    executor: str

    @property
    def runs_per_s(self) -> float:
        return self.ran / self.wall_s if self.wall_s > 0 else 0.0


def reproduce_command(run: RunParams, directory: Path) -> str:
    """The ``hil run`` command that repeats ``run`` alone, with its files in ``directory`` (the
    report writes them there)."""
    argv = ["hil", "run", str(directory / "scenario.yaml"), "--law", run.law, "--seed", str(run.seed)]
    if run.engine == "engine.yaml":
        argv += ["--engine", str(directory / "engine.yaml")]
    elif run.engine is not None:
        argv += ["--engine", run.engine]
    if "model.yaml" in run.files:
        argv += ["--model", str(directory / "model.yaml")]
    if run.duration_s is not None:
        argv += ["--duration", f"{run.duration_s:g}"]
    argv += ["--in-process", "--out", str(directory / "run")]
    return shlex.join(argv)


def _open_store(out: Path, campaign_file: Path, total: int) -> ResultStore:
    """The directory's store: a new one (format by pyarrow's presence) or the one it was made with."""
    meta_path = out / "campaign.json"
    if meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            fmt = meta["format"]
        except (ValueError, KeyError, TypeError) as exc:
            raise CampaignError(f"{meta_path}: not a campaign directory's description ({exc})") from None
        if fmt == "parquet" and not has_pyarrow():
            raise CampaignError(f"{out}: its results are Parquet, but pyarrow is not installed")
    else:
        fmt = "parquet" if has_pyarrow() else "csv"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CampaignError(f"--out {out}: cannot create the output directory: {exc.strerror}") from None
    meta = {"format": fmt, "version": _FORMAT_VERSION, "campaign": str(campaign_file), "runs": total}
    meta_path.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return ResultStore(out, fmt)


def plan(campaign_file: str | Path) -> list[RunParams]:
    """Load and plan a campaign file (every run checked).

    :raises CampaignError: one line naming the file and the key.
    """
    path = Path(campaign_file)
    return plan_runs(load_campaign(path), path)


def run_campaign(
    campaign_file: str | Path,
    out_dir: str | Path,
    *,
    executor: Executor | None = None,
    retry_failed: bool = False,
    progress: TextIO | None = None,
    runs: list[RunParams] | None = None,
) -> CampaignSummary:
    """Run every run of the campaign not yet in ``out_dir`` and write ``out_dir/results.<fmt>``.

    :param executor: where the runs go (default: a local pool of ``os.cpu_count()`` workers).
    :param retry_failed: run again the runs recorded as failed.
    :param progress: the progress line's stream (a terminal only; default stderr).
    :param runs: the plan when the caller has made it already (:func:`plan`).
    :raises CampaignError: a bad campaign file or output directory, before any run.
    :raises KeyboardInterrupt: stopped; the finished runs are stored (the same call resumes).
    """
    path = Path(campaign_file)
    runs = plan(path) if runs is None else runs
    out = Path(out_dir)
    store = _open_store(out, path, len(runs))
    done = store.done_ids()
    if retry_failed:
        done -= store.failed_ids()
    todo = [r for r in runs if r.run_id not in done]
    by_id = {r.run_id: r for r in todo}
    executor = executor or LocalPool()
    bar = Progress("campaign", len(runs), unit="runs", stream=progress)
    finished, ran = len(runs) - len(todo), 0
    failed = len(store.failed_ids() & ({r.run_id for r in runs} - set(by_id))) if finished else 0
    bar.update(finished, f"{failed} failed")
    start = time.perf_counter()
    try:
        for outcome in executor.run(run_job, [(r.run_id, r.job()) for r in todo]):
            run = by_id[outcome.key]
            result = outcome.value if outcome.ok else {"error": outcome.error, "wall_s": None}
            base = {**run.columns(), "status": "failed" if "error" in result else "ok",
                    "error": result.get("error"), "wall_s": result.get("wall_s")}  # fmt: skip
            rows = [{**base, **row} for row in result.get("rows", [])] or [base]
            store.write(run.run_id, rows)
            ran += 1
            finished += 1
            failed += "error" in result
            bar.update(finished, f"{failed} failed")
    finally:
        bar.close()
        wall = time.perf_counter() - start
        table = store.consolidate()
    return CampaignSummary(len(runs), len(runs) - len(todo), ran, failed, wall, table, executor.describe())
