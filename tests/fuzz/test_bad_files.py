"""Each bad-file form of issue 17 ends through the node's own command line in exit code 2 and one line
on stderr naming the file, the key and what is allowed, fast, and before any bus is opened."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

import controller.__main__ as controller_cli
import emulator.__main__ as emulator_cli
from tests.common.test_yamlfile import BILLION_LAUGHS

REPO = Path(__file__).resolve().parents[2]
CASE1 = (REPO / "scenarios" / "case1.yaml").read_text(encoding="utf-8")
ENGINE = REPO / "engines" / "maxxforce13.yaml"


@pytest.fixture(autouse=True)
def _no_bus(monkeypatch: pytest.MonkeyPatch) -> None:
    for cli in (emulator_cli, controller_cli):
        monkeypatch.setattr(cli, "ResilientBus", lambda config: pytest.fail("a bus was opened"))


def _one_error_line(capsys: pytest.CaptureFixture[str], main, argv: list[str]) -> str:
    start = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - start < 10.0  # the defects took 15-36 s
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and len(lines[0]) < 400, lines
    return lines[0]


def _scenario(tmp_path: Path, text: str, data: bytes | None = None) -> str:
    path = tmp_path / "scenario.yaml"
    path.write_bytes(data if data is not None else text.encode("utf-8"))
    return str(path)


def _engine(tmp_path: Path, text: str) -> list[str]:
    path = tmp_path / "engine.yaml"
    path.write_text(f"base: {ENGINE}\nname: bad\n{text}", encoding="utf-8")
    return ["--scenario", str(REPO / "scenarios" / "case1.yaml"), "--engine", str(path), "--mode", "lockstep"]


def test_a_billion_laughs_scenario_is_refused_at_once(tmp_path, capsys) -> None:
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", _scenario(tmp_path, BILLION_LAUGHS)])
    assert "scenario.yaml: bad YAML at line 5: more than 20000 values with the aliases expanded" in line


def test_faults_nested_500_deep_is_one_line_not_a_recursion_error(tmp_path, capsys) -> None:
    text = CASE1 + "faults: " + "[" * 500 + "]" * 500 + "\n"
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", _scenario(tmp_path, text)])
    assert "bad YAML at line 8: nested deeper than 32 levels" in line


def test_one_latin_1_byte_names_the_file_and_the_byte(tmp_path, capsys) -> None:
    data = CASE1.replace("case1-boost-step", "case1-boost-st\u00e9p").encode("latin-1")
    path = _scenario(tmp_path, "", data)
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", path])
    assert line == f"error: {path}: not UTF-8 text (byte 97: b'\\xe9'); expected a YAML file"


def test_a_fault_message_given_as_a_list_names_the_messages_allowed(tmp_path, capsys) -> None:
    text = CASE1 + "faults:\n  - {type: drop, message: [COMBUSTION]}\n"
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", _scenario(tmp_path, text)])
    allowed = line.split("expected a DBC message (", 1)[1].split(")", 1)[0].split(", ")
    assert {"AIRPATH", "COMBUSTION", "SOI_CMD"} <= set(allowed)
    assert line.endswith("got ['COMBUSTION']")


def test_a_negative_bore_is_refused_before_the_bus_not_a_complex_number_at_run_time(tmp_path, capsys) -> None:
    line = _one_error_line(capsys, emulator_cli.main, _engine(tmp_path, "geometry: {bore_m: -0.1}\n"))
    assert line.endswith("engine.yaml: geometry.bore_m: expected > 0 and <= 0.5 m, got -0.1")


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
@pytest.mark.parametrize("key", ["airpath: {c_pa: %s}", "airpath: {c_vol: [-2.0e-4, %s, 1.1]}",
                                 "ecu: {lockstep_wait_s: %s}", "combustion: {tau_A_ms: %s}"])  # fmt: skip
def test_nan_and_infinity_are_refused_in_engine_and_ecu_files(tmp_path, capsys, key: str, value: str) -> None:
    line = _one_error_line(capsys, emulator_cli.main, _engine(tmp_path, key % value + "\n"))
    assert ": expected " in line and line.endswith(("got nan", "got inf", "got -inf"))


@pytest.mark.parametrize("value", [".nan", ".inf"])
def test_nan_and_infinity_are_refused_in_a_scenario(tmp_path, capsys, value: str) -> None:
    text = CASE1.replace("boost_bar: 1.5", f"boost_bar: {value}")
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", _scenario(tmp_path, text)])
    assert "setpoints[0].boost_bar: expected a number in 1..3.2 bar absolute, got " in line


@pytest.mark.parametrize("value", [".nan", ".inf"])
def test_nan_and_infinity_are_refused_in_a_controller_config(tmp_path, capsys, value: str) -> None:
    path = tmp_path / "controller.yaml"
    path.write_text(f"ca50_ref_default_cad: {value}\n", encoding="utf-8")
    line = _one_error_line(capsys, controller_cli.main, ["--config", str(path)])
    assert "ca50_ref_default_cad: expected a number in -20..40 CAD, got " in line


def test_a_model_file_of_dev_zero_is_refused_before_a_byte_is_read(tmp_path, capsys) -> None:
    path = tmp_path / "controller.yaml"
    path.write_text("model_file: /dev/zero\n", encoding="utf-8")
    line = _one_error_line(capsys, controller_cli.main, ["--config", str(path)])
    assert line == "error: /dev/zero: not a regular file (a character device); expected a YAML model file"


def test_coefficients_that_overflow_together_are_refused_with_the_corner_named(tmp_path, capsys) -> None:
    text = (REPO / "controller" / "models" / "default.yaml").read_text(encoding="utf-8")
    path = tmp_path / "model.yaml"
    path.write_text(text.replace("c13: 2.089543247e+05", "c13: 9.0e+08"), encoding="utf-8")
    line = _one_error_line(capsys, controller_cli.main, ["--model", str(path)])
    assert "model.yaml: cylinder 1: the coefficients give no finite SOI (Eq. 35) at speed_rpm 800" in line


@pytest.mark.parametrize("value", ["1.5", "1.0", "true", "'1'"])
def test_an_integer_key_takes_only_an_integer(tmp_path, capsys, value: str) -> None:
    path = tmp_path / "controller.yaml"
    path.write_text(f"source_address: {value}\n", encoding="utf-8")
    line = _one_error_line(capsys, controller_cli.main, ["--config", str(path)])
    assert "controller.yaml: source_address: expected an integer in 0..253, got " in line


def test_the_engines_controller_address_takes_only_an_integer(tmp_path, capsys) -> None:
    line = _one_error_line(capsys, emulator_cli.main, _engine(tmp_path, "ecu: {controller_address: 1.5}\n"))
    assert line.endswith("engine.yaml: ecu.controller_address: expected an integer in 0..253, got 1.5")


def test_a_huge_bad_value_is_quoted_as_a_short_excerpt(tmp_path, capsys) -> None:
    text = CASE1.replace("name: case1-boost-step", "name: [" + ", ".join(["lol"] * 5000) + "]")
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", _scenario(tmp_path, text)])
    assert "name: expected a string, got ['lol', 'lol'," in line and "(35000 characters)" in line


@pytest.mark.parametrize("text,failure", [
    ("airpath: {c_f1: 0.0}", "ZeroDivisionError: float division by zero"),  # the VGT area map's slope
    # volumetric efficiency ~10: the turbo runs off the compressor map (sqrt < 0: NaN in the compiled loop)
    ("airpath: {c_vol: [10.0, 10.0, 10.0]}", "PlantStateError: air-path state became non-finite"),
    ("injection: {hole_diameter_m: 1.0e-7}", "OverflowError: math range error"),
])  # fmt: skip
def test_values_each_in_range_that_the_plant_cannot_run_are_refused_before_the_bus(
    tmp_path, capsys, text: str, failure: str
) -> None:
    line = _one_error_line(capsys, emulator_cli.main, _engine(tmp_path, text + "\n"))
    expected = f"engine.yaml: the plant cannot run with these values at setpoint 0 (t = 0 s): {failure}"
    assert line.endswith(expected)


@pytest.mark.parametrize("engine", ["x" * 300, "a/" + "y" * 300 + ".yaml"])
def test_an_engine_name_too_long_for_the_system_is_one_line(tmp_path, capsys, engine: str) -> None:
    text = CASE1 + f"engine: {engine}\n"
    line = _one_error_line(capsys, emulator_cli.main, ["--scenario", _scenario(tmp_path, text)])
    shipped = "no such engine; shipped engines: maxxforce13, large-spread, worn-injectors (or give a path"
    assert line.endswith((f"{shipped} to a YAML file)", ".yaml: no such engine file"))


def test_a_base_with_a_control_character_is_one_line(tmp_path, capsys) -> None:
    path = tmp_path / "engine.yaml"
    path.write_text('base: "maxx\\x00force13"\nname: bad\n', encoding="utf-8")
    argv = ["--scenario", str(REPO / "scenarios" / "case1.yaml"), "--engine", str(path)]
    line = _one_error_line(capsys, emulator_cli.main, argv)
    assert "engine.yaml: base: expected a shipped engine's name or a path, got 'maxx\\x00force13'" in line
