"""Scenario files: validation errors are one line naming the file, the key and what is allowed,
and the CLI reports them with exit code 2 before any bus is opened."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

import emulator.__main__ as emulator_cli
from emulator.scenario import ScenarioError, load_scenario

REPO = Path(__file__).resolve().parents[2]
GOOD = """\
name: t
duration_s: 2
setpoints:
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 1.5, phi: 0.7, egr: 0.25, ca50_ref: 8}
  - {t: 1, ramp_s: 0.5, speed_rpm: 1500}
"""

#: (case, file text or None for "no such file", words the one-line message must contain)
BAD_FILES = [
    ("unknown_key", GOOD + "colour: red\n", ["colour", "unknown key", "setpoints"]),
    (
        "unknown_setpoint_key",
        GOOD.replace("ca50_ref: 8}", "ca50_ref: 8, torque: 5}"),
        ["setpoints[0].torque", "unknown key", "speed_rpm"],
    ),
    ("missing_first_setpoint_key", GOOD.replace(" egr: 0.25,", ""), ["setpoints[0]", "missing egr"]),
    (
        "out_of_envelope",
        GOOD.replace("speed_rpm: 1200", "speed_rpm: 5000"),
        ["setpoints[0].speed_rpm", "800..2100 rpm", "5000"],
    ),
    (
        "noise_out_of_range",
        GOOD + "noise: {ca50_ccv_std: 9}\n",
        ["noise.ca50_ccv_std", "0..5 CAD", "9"],
    ),
    (
        "setpoint_after_the_end",
        GOOD.replace("{t: 1,", "{t: 3,"),
        ["setpoints[1].t", "0..2 s", "3"],
    ),
    ("bad_yaml", "name: t\nsetpoints: [ {t: 0\n", ["bad YAML", "line"]),
    ("missing_file", None, ["no such scenario file"]),
]


def _write(tmp_path: Path, text: str | None) -> Path:
    path = tmp_path / "scenario.yaml"
    if text is not None:
        path.write_text(text, encoding="utf-8")
    return path


def test_a_valid_scenario_interpolates_ramps_linearly_in_simulated_time(tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path, GOOD))
    assert scenario.targets_at(0.99)["speed_rpm"] == 1200.0
    assert scenario.targets_at(1.25)["speed_rpm"] == pytest.approx(1350.0)
    assert scenario.targets_at(1.5)["speed_rpm"] == 1500.0
    assert scenario.targets_at(1.25)["boost_bar"] == 1.5  # keys not named keep their value
    assert [scenario.phase_at(t) for t in (0.0, 0.99, 1.0)] == [0, 0, 1]


@pytest.mark.parametrize("shipped", sorted((REPO / "scenarios").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_scenario_is_valid(shipped: Path) -> None:
    assert load_scenario(shipped).duration_s > 0


@pytest.mark.parametrize(("case", "text", "words"), BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_a_bad_scenario_is_a_one_line_error_naming_the_file_and_the_key(
    tmp_path: Path, case: str, text: str | None, words: list[str]
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    for word in words:
        assert word in message, (case, message)


@pytest.fixture
def closed_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]  # nothing listens there once closed


@pytest.mark.parametrize(("case", "text", "words"), BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_the_cli_exits_2_on_a_bad_scenario_before_opening_any_bus(
    tmp_path: Path, case: str, text: str | None, words: list[str], closed_port: int, capsys, monkeypatch
) -> None:
    opened = []
    monkeypatch.setattr(emulator_cli, "ResilientBus", lambda config: opened.append(config))
    path = _write(tmp_path, text)
    argv = ["--scenario", str(path), "-i", "socketcand", "-c", "hil0"]
    argv += ["--bus-kwargs", "host=127.0.0.1", f"port={closed_port}"]
    assert emulator_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert opened == []
    assert "cannot open" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0]
    for word in words:
        assert word in lines[0]


def test_a_ramp_per_key_ramps_those_keys_and_steps_the_others() -> None:
    from emulator.scenario import parse_scenario

    scenario = parse_scenario(
        {
            "name": "ramps",
            "duration_s": 20,
            "setpoints": [
                {"t": 0, "speed_rpm": 1200, "charge_temp_K": 300, "boost_bar": 2.0, "phi": 0.5, "egr": 0.0,
                 "ca50_ref": 8},
                {"t": 10, "ramp_s": {"speed_rpm": 0.5}, "speed_rpm": 1500, "egr": 0.5},
            ],
        }  # fmt: skip
    )
    at = scenario.targets_at(10.25)
    assert at["speed_rpm"] == 1350.0 and at["egr"] == 0.5
    assert scenario.targets_at(11.0)["speed_rpm"] == 1500.0


def test_a_ramp_for_a_key_the_entry_does_not_set_is_an_error() -> None:
    import pytest

    from emulator.scenario import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError, match=r"setpoints\[1\]\.ramp_s\.phi: expected a key this entry sets"):
        parse_scenario(
            {
                "name": "bad",
                "duration_s": 20,
                "setpoints": [
                    {"t": 0, "speed_rpm": 1200, "charge_temp_K": 300, "boost_bar": 2.0, "phi": 0.5,
                     "egr": 0.0, "ca50_ref": 8},
                    {"t": 10, "ramp_s": {"phi": 0.5}, "egr": 0.5},
                ],
            }  # fmt: skip
        )
