"""The results table: CSV where pyarrow is missing, with the same rows as Parquet."""

from __future__ import annotations

import bench.campaign.runner as runner
from bench.campaign.results import ResultStore, has_pyarrow
from bench.campaign.runner import run_campaign
from bench.executor import LocalPool

from .conftest import without_wall_time


def test_without_pyarrow_the_results_are_csv_with_the_same_rows(small_campaign, tmp_path, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(runner, "has_pyarrow", lambda: False)
        summary = run_campaign(small_campaign, tmp_path / "csv", executor=LocalPool(1))
    assert summary.table.name == "results.csv"
    csv_rows = without_wall_time(ResultStore(tmp_path / "csv", "csv").read_all())
    assert len(csv_rows) == 4 * 6 and {r["status"] for r in csv_rows} == {"ok"}
    if has_pyarrow():
        run_campaign(small_campaign, tmp_path / "pq", executor=LocalPool(1))
        pq_rows = without_wall_time(ResultStore(tmp_path / "pq", "parquet").read_all())
        assert [r["run_id"] for r in csv_rows] == [r["run_id"] for r in pq_rows]
        assert [r["settle_cycles"] for r in csv_rows] == [r["settle_cycles"] for r in pq_rows]


def test_each_row_carries_the_scores_fields_and_the_runs_parameters(small_campaign, tmp_path):
    run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1))
    fmt = "parquet" if has_pyarrow() else "csv"
    row = ResultStore(tmp_path / "c", fmt).read_all()[0]
    for key in ("run_id", "law", "engine", "seed", "bias_pim_bar", "noise_ca50_meas_std", "status", "phase",
                "cylinder", "settle_cycles", "whole_run_err_std", "cycle_within_1cad"):  # fmt: skip
        assert key in row
