"""Campaign files: what a matrix and draws expand to, and one-line errors (exit 2) before any run."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.campaign.runner import plan
from bench.campaign.spec import CampaignError
from bench.cli import main
from bench.nodes import LAW_NAMES

from .conftest import need_dask, write_campaign

MATRIX = "name: m\nmatrix:\n  scenarios: [CASES/case1.yaml]\n  laws: [adaptive]\n"


def test_a_matrix_is_every_combination_of_its_lists(tmp_path):
    path = write_campaign(
        tmp_path,
        "name: m\nmatrix:\n  scenarios: [CASES/case1.yaml, CASES/case2.yaml]\n"
        "  laws: [all]\n  seeds: [0, 1]\n  bias: {pim_bar: [0.0, 0.1, -0.1]}\n",
    )
    runs = plan(path)
    assert len(runs) == 2 * len(LAW_NAMES) * 2 * 3
    assert len({r.run_id for r in runs}) == len(runs)
    assert {r.bias["pim_bar"] for r in runs} == {0.0, 0.1, -0.1}


def test_draws_run_each_draw_with_every_law_on_the_same_conditions(tmp_path):
    path = write_campaign(
        tmp_path,
        "name: d\ndraws:\n  count: 3\n  seed: 5\n  scenarios: [CASES/case1.yaml]\n"
        "  laws: [all]\n  bias: {tim_K: [-5, 5]}\n",
    )
    runs = plan(path)
    assert len(runs) == 3 * len(LAW_NAMES)
    for draw in range(3):
        same = [r for r in runs if r.draw == draw]
        assert [r.law for r in same] == list(LAW_NAMES)
        assert len({(r.seed, r.bias["tim_K"]) for r in same}) == 1
        assert -5 <= same[0].bias["tim_K"] <= 5


def test_the_same_campaign_file_gives_the_same_run_ids(tmp_path):
    path = write_campaign(
        tmp_path,
        "name: d\ndraws:\n  count: 2\n  scenarios: [CASES/case1.yaml]\n"
        "  laws: [pid]\n  noise: {ca50_meas_std: [0, 1]}\n",
    )
    assert [r.run_id for r in plan(path)] == [r.run_id for r in plan(path)]


def test_a_run_id_changes_with_the_scenario_files_text(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(Path(_case(1)).read_text(encoding="utf-8"), encoding="utf-8")
    path = write_campaign(tmp_path, "name: m\nmatrix:\n  scenarios: [s.yaml]\n  laws: [pid]\n")
    before = plan(path)[0].run_id
    scenario.write_text(scenario.read_text(encoding="utf-8").replace("duration_s: 20", "duration_s: 19"))
    assert plan(path)[0].run_id != before


def _case(n: int) -> str:
    from .conftest import REPO

    return str(REPO / "scenarios" / f"case{n}.yaml")


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ("name: x\n", "expected a matrix, draws or both"),
        (MATRIX + "  speed: [1]\n", "matrix.speed: unknown key"),
        (MATRIX.replace("[adaptive]", "[fuzzy]"), "matrix.laws[0]: expected one of"),
        (MATRIX + "  bias: {boost: [0.1]}\n", "matrix.bias.boost: unknown key; allowed: pim_bar"),
        (MATRIX + "  bias: {pim_bar: [2.0]}\n", "matrix.bias.pim_bar[0]: expected -0.5..0.5 bar"),
        (MATRIX + "  seeds: [-1]\n", "matrix.seeds[0]: expected"),
        (MATRIX.replace("case1", "case9"), "matrix.scenarios[0]:"),
        (MATRIX + "  engines: [no-such-engine]\n", "engine"),
        (MATRIX + "  faults: [[{type: drop, message: NOPE}]]\n", "faults[0].message"),
        ("name: d\ndraws:\n  count: 0\n  scenarios: [CASES/case1.yaml]\n  laws: [pid]\n", "draws.count"),
        (
            "name: d\ndraws:\n  count: 2\n  scenarios: [CASES/case1.yaml]\n  laws: [pid]\n"
            "  bias: {tim_K: [5, -5]}\n",
            "draws.bias.tim_K: expected [low, high]",
        ),
        ("name: [oops\n", "bad YAML"),
    ],
)
def test_a_bad_campaign_file_is_one_line_naming_the_key_and_exits_2(tmp_path, capsys, body, expected):
    path = write_campaign(tmp_path, body)
    with pytest.raises(CampaignError, match="campaign.yaml"):
        plan(path)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and expected in err, err
    assert not out.exists()


def test_a_missing_campaign_file_exits_2(tmp_path, capsys):
    assert main(["campaign", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such campaign file" in capsys.readouterr().err


def test_a_bad_dask_address_exits_2_before_any_run(small_campaign, tmp_path, capsys):
    need_dask()
    assert main(["campaign", str(small_campaign), "--out", str(tmp_path / "o"), "--dask", "nowhere"]) == 2
    assert "--dask: expected local:N" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_drive_cycle_scenario_ships_its_csv_with_the_job_and_runs_without_it_on_disk(tmp_path):
    from bench.campaign.runner import run_job

    body = "name: c\nduration_s: 1.5\nmatrix:\n  scenarios: [CASES/cycle-synthetic.yaml]\n  laws: [pid]\n"
    path = write_campaign(tmp_path, body)
    (run,) = plan(path)
    assert "drive_cycle.csv" in run.files and "drive_cycle: drive_cycle.csv" in run.files["scenario.yaml"]
    result = run_job(run.job())
    assert "error" not in result and result["rows"]


def test_an_engine_file_of_the_campaign_is_shipped_merged_and_named_as_written(tmp_path):
    from bench.campaign.runner import run_job

    (tmp_path / "mine.yaml").write_text("base: maxxforce13\nname: mine\n", encoding="utf-8")
    body = MATRIX.replace("name: m", "name: m\nduration_s: 1.0") + "  engines: [mine.yaml]\n"
    path = write_campaign(tmp_path, body)
    (run,) = plan(path)
    assert run.engine == "engine.yaml" and "base:" not in run.files["engine.yaml"]
    assert run.columns()["engine"] == "mine.yaml"
    assert "error" not in run_job(run.job())
