"""Engine files: shipped engines by name, variants as a base plus what differs, one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

import engines
from emulator.config import EngineFileError, load_engine_file


def test_the_default_engine_is_the_shipped_maxxforce13_file() -> None:
    assert engines.resolve(None) == engines.ENGINES_DIR / "maxxforce13.yaml"
    assert engines.names()[0] == "maxxforce13"


def test_a_shipped_engine_is_found_by_its_name() -> None:
    for name in engines.names():
        plant, _ = load_engine_file(name)
        assert plant.name == name


def test_an_unknown_engine_name_is_one_line_naming_the_shipped_ones() -> None:
    with pytest.raises(EngineFileError, match=r"^nosuch: no such engine; shipped engines: maxxforce13"):
        engines.resolve("nosuch")


def test_a_variant_changes_only_what_it_states(tmp_path: Path) -> None:
    variant = tmp_path / "hot.yaml"
    variant.write_text("base: maxxforce13\nname: hot\ngeometry: {compression_ratio: 16.0}\n")
    base, _ = load_engine_file(None)
    plant, _ = load_engine_file(variant)
    assert plant.name == "hot" and plant.geometry.compression_ratio == 16.0
    assert plant.geometry.bore_m == base.geometry.bore_m and plant.airpath == base.airpath


def test_a_variant_without_a_name_is_named_after_its_file_not_its_base(tmp_path: Path) -> None:
    variant = tmp_path / "low-cr.yaml"
    variant.write_text("base: maxxforce13\ngeometry: {compression_ratio: 16.0}\n")
    plant, _ = load_engine_file(variant)
    assert plant.name == "low-cr"


def test_a_variant_may_name_its_base_by_a_relative_path(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("base: maxxforce13\nname: a\ngeometry: {compression_ratio: 16.5}\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\nname: b\n")
    plant, _ = load_engine_file(tmp_path / "b.yaml")
    assert plant.name == "b" and plant.geometry.compression_ratio == 16.5


def test_a_misspelled_key_in_a_variant_is_rejected_by_the_plant_loader(tmp_path: Path) -> None:
    variant = tmp_path / "typo.yaml"
    variant.write_text("base: maxxforce13\ngeometry: {compresion_ratio: 16.0}\n")
    with pytest.raises(EngineFileError, match=r"typo.yaml: .*compresion_ratio"):
        load_engine_file(variant)


def test_a_cycle_of_bases_is_an_error_not_a_hang(tmp_path: Path) -> None:
    (tmp_path / "x.yaml").write_text("base: y.yaml\n")
    (tmp_path / "y.yaml").write_text("base: x.yaml\n")
    with pytest.raises(EngineFileError, match="levels of bases"):
        load_engine_file(tmp_path / "x.yaml")


def test_a_base_that_is_not_a_name_is_an_error(tmp_path: Path) -> None:
    variant = tmp_path / "v.yaml"
    variant.write_text("base: [1, 2]\n")
    with pytest.raises(EngineFileError, match=r"v.yaml: base: expected"):
        load_engine_file(variant)


def _scenario(tmp_path: Path, engine: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(
        "name: s\nduration_s: 1\n"
        f"engine: {engine}\n"
        "setpoints:\n  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 1.5, phi: 0.7, egr: 0.25,"
        " ca50_ref: 8}\n"
    )
    return path


def test_a_scenario_may_name_a_shipped_engine() -> None:
    from emulator.scenario import parse_scenario

    scenario = parse_scenario(
        {"name": "s", "duration_s": 1, "engine": "maxxforce13",
         "setpoints": [{"t": 0, "speed_rpm": 1200, "charge_temp_K": 300, "boost_bar": 1.5, "phi": 0.7,
                        "egr": 0.25, "ca50_ref": 8}]}  # fmt: skip
    )
    assert scenario.engine_file() == str(engines.resolve("maxxforce13"))


def test_a_scenario_engine_path_is_relative_to_the_scenario_file(tmp_path: Path) -> None:
    from emulator.scenario import load_scenario

    (tmp_path / "mine.yaml").write_text("base: maxxforce13\nname: mine\n")
    scenario = load_scenario(_scenario(tmp_path, "mine.yaml"))
    assert load_engine_file(scenario.engine_file())[0].name == "mine"


def test_a_scenario_naming_an_unknown_engine_is_one_line_naming_the_key(tmp_path: Path) -> None:
    from emulator.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match=r"s.yaml: engine: nosuch: no such engine"):
        load_scenario(_scenario(tmp_path, "nosuch"))


def test_the_emulator_runs_the_scenario_engine_unless_the_command_line_names_one(tmp_path: Path) -> None:
    from emulator.__main__ import build_parser, prepare

    (tmp_path / "mine.yaml").write_text("base: maxxforce13\nname: mine\n")
    path = _scenario(tmp_path, "mine.yaml")
    assert prepare(build_parser().parse_args(["--scenario", str(path)])).engine.cfg.name == "mine"
    args = build_parser().parse_args(["--scenario", str(path), "--engine", "maxxforce13"])
    assert prepare(args).engine.cfg.name == "maxxforce13"


def test_hil_paper_with_an_unknown_engine_is_a_usage_error_before_any_run(tmp_path: Path, capsys) -> None:
    from bench.cli import main

    code = main(["paper", "--engine", "nosuch", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --engine: nosuch: no such engine")
    assert not (tmp_path / "o").exists()


def test_a_sweep_records_its_engine_and_resume_refuses_another(tmp_path: Path) -> None:
    import json

    from bench.calibration.sweep import SweepError, run_sweep

    (tmp_path / "mine.yaml").write_text("base: maxxforce13\nname: mine\n")
    out = tmp_path / "sw"
    run_sweep(1, out, workers=1, duration_s=0.5, window_s=0.2, engine=str(tmp_path / "mine.yaml"))
    assert json.loads((out / "sweep.json").read_text())["engine"] == str(tmp_path / "mine.yaml")
    with pytest.raises(SweepError, match="rerun without --resume"):
        run_sweep(1, out, workers=1, duration_s=0.5, window_s=0.2, resume=True)
