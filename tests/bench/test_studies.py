"""hil studies: Table 12 with every law of the controller, the paper's figures beside the adaptive law."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

import bench.studies as studies
from bench.paper_figures import TABLE12_ERR_STD
from controller.modes import LawName


@pytest.fixture
def fake_table12_runs(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str]]:
    """Runs replaced by records: (law, output directory name); every cylinder's whole-run std is
    1.0 + noise, its steady-state std 0.1 + noise, its settle 4 cycles and never within 0.1 CAD."""
    calls: list[tuple[str, str]] = []

    def fake_run(scenario: Path, law: str, out: Path, **_: Any) -> SimpleNamespace:
        noise = 0.5 if "noise0.5" in Path(scenario).name else 0.0
        calls.append((law, Path(out).name))
        row = {"phase": 0, "err_std": 0.1 + noise, "settle_cycles": 4, "settle_cycles_0p1": None}
        rows = [{**row, "cylinder": c} for c in range(1, 7)]
        return SimpleNamespace(log=noise, metrics={"rows": rows})

    monkeypatch.setattr(studies, "run_scenario", fake_run)
    monkeypatch.setattr(studies, "load_run", lambda noise: noise)
    monkeypatch.setattr(
        studies, "whole_run_err_std", lambda noise: {str(c): 1.0 + noise for c in range(1, 7)}
    )
    return calls


def test_table12_runs_every_law_without_and_with_noise(tmp_path: Path, fake_table12_runs) -> None:
    rows = studies.table12(tmp_path, bus=None, progress=None)
    laws = [law.value for law in LawName]
    assert fake_table12_runs == [(law, f"table12-{law}-noise{n}") for law in laws for n in ("0", "0.5")]
    assert [(r["law"], r["cylinder"]) for r in rows] == [(law, c) for law in laws for c in range(1, 7)]


def test_the_papers_table12_figures_sit_beside_the_adaptive_law_only(
    tmp_path: Path, fake_table12_runs
) -> None:
    rows = studies.table12(tmp_path, bus=None, progress=None)
    for r in rows:
        expected = TABLE12_ERR_STD[r["cylinder"]] if r["law"] == "adaptive" else (None, None)
        assert (r["paper_no_noise"], r["paper_noise"]) == expected
        assert (r["ours_no_noise"], r["ours_noise"]) == (1.0, 1.5)
        assert (r["ss_std_no_noise"], r["ss_std_noise"]) == (0.1, 0.6)


def test_the_table12_markdown_has_a_row_per_law_and_cylinder(tmp_path: Path, fake_table12_runs) -> None:
    rows = studies.table12(tmp_path, bus=None, progress=None)
    md = studies.studies_markdown({"table11": [], "table12": rows})
    assert "| adaptive | 2 | 1.0000 | 1.5000 | 1.5743 | 1.6151 | 0.1000 | 0.6000 | 4 / never |" in md
    assert "| pid | 6 | 1.0000 | 1.5000 | — | — | 0.1000 | 0.6000 | 4 / never |" in md
