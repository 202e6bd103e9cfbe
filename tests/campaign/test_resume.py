"""An interrupted campaign resumes: only the missing runs run, and the table ends complete."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from bench.campaign.results import ResultStore
from bench.campaign.runner import run_campaign
from bench.executor import LocalPool, Outcome

from .conftest import without_wall_time


class _StopAfter(LocalPool):
    """One worker in this process; Ctrl-C after ``n`` finished runs."""

    def __init__(self, n: int) -> None:
        super().__init__(1)
        self.n = n

    def run(self, fn: Any, jobs: Any) -> Iterator[Outcome]:
        for i, outcome in enumerate(super().run(fn, jobs)):
            yield outcome
            if i + 1 == self.n:
                raise KeyboardInterrupt


class _Counting(LocalPool):
    """One worker in this process; remembers which runs it was given."""

    def __init__(self) -> None:
        super().__init__(1)
        self.keys: list[str] = []

    def run(self, fn: Any, jobs: Any) -> Iterator[Outcome]:
        self.keys += [key for key, _ in jobs]
        return super().run(fn, jobs)


def test_an_interrupted_campaign_keeps_its_finished_runs(small_campaign, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_campaign(small_campaign, tmp_path / "c", executor=_StopAfter(2))
    assert len(ResultStore(tmp_path / "c", "parquet" if _parquet() else "csv").done_ids()) == 2


def test_resuming_runs_only_the_missing_runs_and_gives_the_uninterrupted_table(small_campaign, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_campaign(small_campaign, tmp_path / "c", executor=_StopAfter(1))
    fmt = "parquet" if _parquet() else "csv"
    done_before = ResultStore(tmp_path / "c", fmt).done_ids()
    counting = _Counting()
    summary = run_campaign(small_campaign, tmp_path / "c", executor=counting)
    assert summary.skipped == 1 and summary.ran == 3
    assert len(counting.keys) == 3 and not set(counting.keys) & done_before
    run_campaign(small_campaign, tmp_path / "whole", executor=LocalPool(1))
    resumed = without_wall_time(ResultStore(tmp_path / "c", fmt).read_all())
    assert resumed == without_wall_time(ResultStore(tmp_path / "whole", fmt).read_all())


def test_a_finished_campaign_run_again_runs_nothing(small_campaign, tmp_path):
    run_campaign(small_campaign, tmp_path / "c", executor=LocalPool(1))
    counting = _Counting()
    summary = run_campaign(small_campaign, tmp_path / "c", executor=counting)
    assert summary.ran == 0 and summary.skipped == 4 and counting.keys == []


def _parquet() -> bool:
    from bench.campaign.results import has_pyarrow

    return has_pyarrow()
