"""Paper report and target verdicts on crafted metrics documents."""

from __future__ import annotations

import json
from pathlib import Path

from bench.paper_figures import PAPER_CASES, TABLE12_ERR_STD, case_key, law_key, paper_phase
from bench.report import paper_report, targets_met, write_paper


def _doc(scenario: str, law: str, phases: list[tuple[int | None, float | None, float | None, float]]) -> dict:
    """A metrics document whose summary phases are (settle max, ss min, ss max, overshoot max)."""
    return {
        "scenario": scenario,
        "law": law,
        "rows": [],
        "summary": {
            "phases": [
                {
                    "phase": i,
                    "settle_cycles_max": s,
                    "ss_err_min": lo,
                    "ss_err_max": hi,
                    "overshoot_min": 0.0,
                    "overshoot_max": o,
                    "start_s": 0.0,
                    "end_s": 10.0,
                    "ca50_ref": 8.0,
                }
                for i, (s, lo, hi, o) in enumerate(phases)
            ],
            "whole_run_err_std": {str(c): 1.0 + c / 100 for c in range(1, 7)},
            "frames": {"total": 0},
        },
    }


def test_targets_met_adaptive() -> None:
    assert targets_met(_doc("case1", "adaptive", [(4, -0.05, 0.07, 1.5), (10, -0.1, 0.1, 0.8)])) == {
        "settle": True,
        "ss_error": True,
    }
    assert targets_met(_doc("case1", "adaptive", [(4, -0.05, 0.07, 1.5), (11, -0.05, 0.12, 0.8)])) == {
        "settle": False,
        "ss_error": False,
    }
    assert targets_met(_doc("case1", "adaptive", [(None, None, None, 0.0)])) == {
        "settle": False,
        "ss_error": False,
    }


def test_targets_met_feedforward_and_pid() -> None:
    ff = _doc("case4", "feedforward", [(3, 0.08, 0.23, 0.3), (7, 0.94, 1.21, 1.3)])
    assert targets_met(ff) == {"settle": True, "ss_error": True}
    assert targets_met(_doc("case4", "feedforward", [(3, 0.1, 1.31, 0.3)]))["ss_error"] is False
    assert targets_met(_doc("case4", "adaptive", [(3, 0.08, 0.23, 0.3)]))["ss_error"] is False
    assert targets_met(_doc("case1", "pid", [(30, -0.1, 0.1, 2.0)])) == {}
    assert targets_met(_doc("case1", "adaptive", [])) == {"settle": False, "ss_error": False}


def test_paper_figures_lookup() -> None:
    assert case_key("Case 2") == "case2" and case_key("case_3_speed") == "case3" and case_key("noise") is None
    assert law_key("FF") == "feedforward"
    assert paper_phase("case1", "adaptive", 0).ss_err == (-0.04, 0.06)
    assert paper_phase("case2", "adaptive", 1).overshoot == (0.6, 1.2)
    assert paper_phase("case4", "feedforward", 1).ss_err == (0.94, 1.21)
    assert paper_phase("case1", "pid", 0).ss_err_bound == 0.1
    assert paper_phase("case2", "pid", 0) is None and paper_phase("case1", "adaptive", 2) is None
    assert set(PAPER_CASES) == {"case1", "case2", "case3", "case4"}
    assert TABLE12_ERR_STD[2] == (1.5743, 1.6151)


def test_paper_report_shows_both_numbers() -> None:
    docs = [
        _doc("case2", "adaptive", [(4, -0.031, 0.052, 0.5), (6, -0.07, 0.11, 0.9)]),
        _doc("case2", "feedforward", [(2, -0.09, 0.08, 0.2), (3, -0.03, 0.13, 0.1)]),
        _doc("case1", "pid", [(None, -0.1, 0.1, 2.0), (40, -0.1, 0.1, 2.0)]),
        _doc("ramp", "adaptive", [(1, 0.0, 0.01, 0.0)]),
    ]
    md = paper_report(docs)
    assert md.count("| Case | Law | Phase |") == 1  # one table
    rows = [line for line in md.splitlines() if line.startswith("| Case ") or line.startswith("| ramp")]
    assert [r.split(" | ")[:3] for r in rows[1:]] == [
        ["| Case 1", "pid", "0"], ["| Case 1", "pid", "1"], ["| Case 2", "adaptive", "0"],
        ["| Case 2", "adaptive", "1"], ["| Case 2", "feedforward", "0"], ["| Case 2", "feedforward", "1"],
        ["| ramp (not in the paper)", "adaptive", "0"],
    ]  # fmt: skip
    assert (
        "| Case 2 | adaptive | 1 | 6 | <= 10 | — | — | -0.07..0.11 | -0.08..0.09 | — | 0.00..0.90 "
        "| 0.60..1.20 |" in md
    )
    assert "| Case 2 | feedforward | 0 | 2 | <= 10 | — | — | -0.09..0.08 | -0.09..0.08 |" in md
    assert "| Case 1 | pid | 0 | never | — | — | — | -0.10..0.10 | ±0.1 |" in md
    assert md.splitlines()[[i for i, r in enumerate(md.splitlines()) if r.startswith("| ramp")][0]].endswith(
        "| — |"
    )
    assert (
        "case2 / adaptive: steady-state error within ±0.1 CAD: NOT met (band phase 0: -0.031..0.052, "
        "phase 1: -0.070..0.110)" in md
    )
    assert "case2 / adaptive: within ±1 CAD in <= 10 cycles after activation and after each change: met" in md
    assert "case2 / feedforward: steady-state error within ±1.3 CAD: met" in md
    assert "case1 / pid: no target for this law (reported only)" in md
    assert "Table 12" in md and "| case2 | adaptive | 2 | 1.0200 | 1.5743 | 1.6151 |" in md
    assert "| case2 | feedforward | 2 | 1.0200 | — | — |" in md
    assert "| ramp | adaptive |" not in md  # Table 12 is Case 2's


def test_the_table_carries_every_score_v2_column_next_to_the_papers_figure() -> None:
    doc = _doc("case3-speed-phi", "adaptive", [(1, -0.01, 0.0, 0.73), (4, -0.012, 0.013, 0.97)])
    doc["summary"]["phases"][1].update(
        settle_cycles_0p5_max=9, settle_cycles_0p1_max=None, err_std_max=0.0061, peak_err_max=1.234,
        iae_max=17.26,
    )  # fmt: skip
    md = paper_report([doc])
    assert (
        "| Case 3 | adaptive | 1 | 4 | <= 10 | 9 | never | -0.01..0.01 | -0.04..0.08 | 0.006 | 0.00..0.97 "
        "| — | 1.23 | 0.40 (-0.40..0.26) | 17.3 | Fig. 15, Table 9 |" in md
    )


def test_a_law_the_paper_does_not_have_gets_empty_paper_columns() -> None:
    md = paper_report([_doc("case4", "pid", [(2, 0.0, 0.01, 0.3)])])
    row = next(line for line in md.splitlines() if line.startswith("| Case 4 | pid"))
    cells = row.strip("|").split(" | ")
    assert cells[4].strip() == "—" and cells[8] == "—" and cells[-1].strip() == "—"
    assert "case4 / pid: no target for this law (reported only)" in md


def test_write_paper(tmp_path: Path) -> None:
    docs = [_doc("case3", "adaptive", [(4, -0.08, float("nan"), 0.5)])]
    json_path, md_path = write_paper(docs, tmp_path / "out")
    loaded = json.loads(json_path.read_text())
    assert loaded[0]["summary"]["phases"][0]["ss_err_max"] is None
    assert loaded[0]["scenario"] == "case3"
    assert md_path.read_text().startswith("# HIL results vs. the paper")
    assert "-0.08..0.03" in md_path.read_text()  # the paper's Case 3 adaptive phase 0 band


def _with(doc: dict, **fields: list) -> dict:
    """``doc`` with per-phase summary fields set (one value per phase)."""
    for name, values in fields.items():
        for phase, value in zip(doc["summary"]["phases"], values, strict=True):
            phase[name] = value
    return doc


def test_hybrid_needs_one_cad_in_5_cycles_and_half_cad_in_10() -> None:
    phases = [(5, -0.05, 0.05, 0.5), (1, -0.1, 0.1, 0.4)]
    ok = _with(_doc("case4", "hybrid", phases), settle_cycles_0p5_max=[10, 3])
    assert targets_met(ok) == {"settle": True, "ss_error": True, "settle_0p5": True}
    slow_1 = _with(_doc("case4", "hybrid", [(6, -0.05, 0.05, 0.5)]), settle_cycles_0p5_max=[6])
    assert targets_met(slow_1)["settle"] is False
    slow_half = _with(_doc("case4", "hybrid", [(2, -0.05, 0.05, 0.5)]), settle_cycles_0p5_max=[11])
    assert targets_met(slow_half)["settle_0p5"] is False
    never_half = _with(_doc("case4", "hybrid", [(2, -0.05, 0.05, 0.5)]), settle_cycles_0p5_max=[None])
    assert targets_met(never_half)["settle_0p5"] is False


def test_hybrid_peak_after_a_change_is_compared_with_feedforward_in_the_same_case() -> None:
    from bench.report import peak_verdicts

    hy = _with(_doc("case4", "hybrid", [(1, 0, 0, 0), (1, 0, 0, 0)]), peak_err_max=[3.0, 0.48])
    ff = _with(_doc("case4", "feedforward", [(1, 0, 0, 0), (1, 0, 0, 0)]), peak_err_max=[0.1, 4.31])
    other = _with(_doc("case2", "feedforward", [(1, 0, 0, 0), (1, 0, 0, 0)]), peak_err_max=[0.0, 0.0])
    # phase 0 (activation) is not a change; case2 has no hybrid run
    assert peak_verdicts([hy, ff, other]) == [("case4", "hybrid", "feedforward", 1, 0.48, 4.31, True)]
    worse = _with(_doc("case4", "hybrid", [(1, 0, 0, 0), (1, 0, 0, 0)]), peak_err_max=[0.0, 5.0])
    assert peak_verdicts([worse, ff])[0][-1] is False
    report = paper_report([worse, ff])
    assert "peak |error| after the change of phase 1 below feedforward's: NOT met" in report
