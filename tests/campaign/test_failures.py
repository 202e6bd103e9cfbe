"""A failing run is a row with its one-line error; the campaign goes on and exits 0."""

from __future__ import annotations

import io

import bench.inprocess
from bench.campaign.results import ResultStore, has_pyarrow
from bench.campaign.runner import run_campaign
from bench.cli import main
from bench.executor import LocalPool


def _fail_pid(real):
    def run(spec, **kwargs):
        if spec.law == "pid":
            raise RuntimeError("plant diverged\nsecond line")
        return real(spec, **kwargs)

    return run


def test_a_failing_run_is_recorded_with_its_one_line_error_and_the_others_are_scored(
    small_campaign, tmp_path, monkeypatch
):
    monkeypatch.setattr(bench.inprocess, "run_in_process", _fail_pid(bench.inprocess.run_in_process))
    summary = run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1))
    assert summary.failed == 2 and summary.ran == 4
    rows = ResultStore(tmp_path / "c", "parquet" if has_pyarrow() else "csv").read_all()
    failed = [r for r in rows if r["status"] == "failed"]
    assert [r["law"] for r in failed] == ["pid", "pid"]
    assert all(r["error"] == "RuntimeError: plant diverged | second line" for r in failed)
    assert all(r["settle_cycles"] is None for r in failed)
    assert {r["law"] for r in rows if r["status"] == "ok"} == {"adaptive"}


def test_a_campaign_with_a_failing_run_exits_0_and_lists_it_in_the_report(
    small_campaign, tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(bench.inprocess, "run_in_process", _fail_pid(bench.inprocess.run_in_process))
    out = tmp_path / "c"
    assert main(["campaign", str(small_campaign), "--out", str(out), "--workers", "1"]) == 0
    assert "2 failed" in capsys.readouterr().out
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "### Failed runs (2)" in report and "RuntimeError: plant diverged" in report


def test_retry_failed_runs_the_failed_runs_again(small_campaign, tmp_path, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(bench.inprocess, "run_in_process", _fail_pid(bench.inprocess.run_in_process))
        run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1))
    summary = run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1), retry_failed=True)
    assert summary.ran == 2 and summary.failed == 0


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_line_on_a_terminal_counts_runs_done_and_failed(small_campaign, tmp_path, monkeypatch):
    monkeypatch.setattr(bench.inprocess, "run_in_process", _fail_pid(bench.inprocess.run_in_process))
    tty = _Tty()
    run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1), progress=tty)
    last = tty.getvalue().strip().split("\r")[-1]
    assert "campaign: 4 / 4 runs" in last and "ETA" in last and last.endswith("2 failed")


def test_the_progress_line_is_quiet_off_a_terminal(small_campaign, tmp_path):
    stream = io.StringIO()
    run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1), progress=stream)
    assert stream.getvalue() == ""
