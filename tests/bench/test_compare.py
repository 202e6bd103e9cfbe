"""hil compare: paper runs side by side, one-line errors for runs that are not paper runs."""

from __future__ import annotations

import json
from pathlib import Path

from bench.cli import main
from bench.compare import compare_markdown


def _doc(law: str, settle: int | None, lo: float, hi: float) -> dict:
    phase = {"phase": 0, "settle_cycles_max": settle, "ss_err_min": lo, "ss_err_max": hi,
             "overshoot_max": 0.5}  # fmt: skip
    return {"scenario": "case2-ca50-step", "law": law, "rows": [], "summary": {"phases": [phase]}}


def test_each_run_is_a_column_with_every_score_v2_figure() -> None:
    v2 = _doc("adaptive", 3, -0.05, 0.05)
    v2["summary"]["phases"][0].update(
        settle_cycles_0p5_max=7,
        settle_cycles_0p1_max=None,
        err_std_max=0.0123,
        peak_err_max=2.345,
        iae_max=41.26,
    )
    runs = [[v2], [_doc("adaptive", None, -2.0, 1.0)]]
    text = compare_markdown(["a", "b"], runs)
    row = next(line for line in text.splitlines() if line.startswith("| case2-ca50-step | adaptive | 0 |"))
    assert row == (
        "| case2-ca50-step | adaptive | 0 | 3 / 7 / never · -0.05..0.05 · 0.012 · 0.50 · 2.35 · 41.3 "
        "| never / — / — · -2.00..1.00 · — · 0.50 · — · — |"
    )
    assert "settle cycles ±1 / ±0.5 / ±0.1 CAD" in text


def test_the_targets_row_says_which_run_meets_the_paper_targets() -> None:
    runs = [[_doc("feedforward", 3, -1.0, 1.0)], [_doc("feedforward", 3, -1.5, 0.0)]]
    text = compare_markdown(["a", "b"], runs)
    row = next(line for line in text.splitlines() if "| targets |" in line)
    assert row.endswith("| met | NOT met (ss_error) |")


def test_a_directory_without_paper_json_is_a_usage_error(tmp_path: Path, capsys) -> None:
    code = main(["compare", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "paper.json: missing" in err[0]


def test_labels_must_match_the_runs(tmp_path: Path, capsys) -> None:
    (tmp_path / "paper.json").write_text(json.dumps([_doc("adaptive", 1, 0.0, 0.0)]))
    code = main(["compare", str(tmp_path), "--labels", "a,b"])
    assert code == 2 and "--labels: expected 1 labels, got 2" in capsys.readouterr().err


def test_compare_prints_the_table_of_real_paper_runs(tmp_path: Path, capsys) -> None:
    (tmp_path / "paper.json").write_text(json.dumps([_doc("adaptive", 1, 0.0, 0.0)]))
    assert main(["compare", str(tmp_path), "--labels", "default"]) == 0
    assert "| case | law | phase | default |" in capsys.readouterr().out
