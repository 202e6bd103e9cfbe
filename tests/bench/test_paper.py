"""hil paper runs every law the controller has on every paper case, and reports them in one table."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

import bench.paper as paper
from controller.modes import LawName


def test_the_paper_laws_are_the_controllers_laws_in_its_order() -> None:
    assert paper.PAPER_LAWS == tuple(law.value for law in LawName)


def test_every_paper_case_is_run_with_every_law() -> None:
    assert paper.PAPER_SCENARIOS == ("case1.yaml", "case2.yaml", "case3.yaml", "case4.yaml")
    assert paper.PAPER_RUNS == tuple((s, law.value) for s in paper.PAPER_SCENARIOS for law in LawName)
    for scenario in paper.PAPER_SCENARIOS:
        assert (paper.SCENARIO_DIR / scenario).is_file()


def _phase(i: int) -> dict[str, Any]:
    return {"phase": i, "settle_cycles_max": 3, "ss_err_min": -0.01, "ss_err_max": 0.01}


@pytest.fixture
def fake_runs(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str, Path]]:
    """``run_scenario`` replaced by one that records (scenario, law, out) and scores two phases."""
    calls: list[tuple[str, str, Path]] = []

    def fake(scenario: Path, law: str, out: Path, **_: Any) -> SimpleNamespace:
        calls.append((Path(scenario).name, law, Path(out)))
        doc = {"scenario": Path(scenario).stem, "law": law, "rows": [],
               "summary": {"phases": [_phase(0), _phase(1)], "whole_run_err_std": {}}}  # fmt: skip
        return SimpleNamespace(metrics=doc)

    monkeypatch.setattr(paper, "run_scenario", fake)
    return calls


def test_run_paper_runs_each_case_law_pair_once_into_its_own_directory(tmp_path: Path, fake_runs) -> None:
    docs = paper.run_paper(tmp_path, in_process=True)
    assert [(s, law) for s, law, _ in fake_runs] == list(paper.PAPER_RUNS)
    assert len({out for *_, out in fake_runs}) == len(paper.PAPER_RUNS)
    assert (tmp_path / "case4-pid") in {out for *_, out in fake_runs}
    assert len(docs) == len(paper.PAPER_RUNS)


def test_paper_md_has_one_table_with_two_rows_per_case_and_law(tmp_path: Path, fake_runs) -> None:
    paper.run_paper(tmp_path, in_process=True)
    md = (tmp_path / "paper.md").read_text(encoding="utf-8")
    assert md.count("| Case | Law | Phase |") == 1
    for case in (1, 2, 3, 4):
        for law in LawName:
            rows = [line for line in md.splitlines() if line.startswith(f"| Case {case} | {law.value} |")]
            assert len(rows) == 2
