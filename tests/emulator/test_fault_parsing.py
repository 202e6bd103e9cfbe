"""Fault definitions from a scenario's ``faults:`` list and from ``--fault KIND:MESSAGE[:SIGNAL][:k=v]``:
the valid forms, and one clear line (exit 2, before any bus is opened) for each mistake."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import emulator.__main__ as emulator_cli
from dbc import Codec
from emulator.faults import Fault, FaultError, parse_cli_fault, parse_fault
from emulator.scenario import ScenarioError, load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "scenarios" / "case1.yaml"


@pytest.fixture(name="no_bus")
def no_bus_fixture(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(emulator_cli, "ResilientBus", lambda config: pytest.fail("bus opened"))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("drop:COMBUSTION", Fault("drop", "COMBUSTION")),
        (
            "drop:COMBUSTION:probability=0.3:start_s=5:end_s=7",
            Fault("drop", "COMBUSTION", start_s=5.0, end_s=7.0, probability=0.3),
        ),
        ("delay:SOI_CMD:delay_s=0.1", Fault("delay", "SOI_CMD", delay_s=0.1)),
        ("freeze:AIRPATH:start_s=1", Fault("freeze", "AIRPATH", start_s=1.0)),
        ("corrupt_crc:SOI_CMD", Fault("corrupt_crc", "SOI_CMD")),
        ("corrupt_counter:COMBUSTION:mode=jump", Fault("corrupt_counter", "COMBUSTION", mode="jump")),
        ("corrupt_counter:BENCH_CMD", Fault("corrupt_counter", "BENCH_CMD", mode="repeat")),
        ("stop:EEC1:start_s=2", Fault("stop", "EEC1", start_s=2.0)),
        (
            "signal:AIRPATH:IntakeManifoldPressure:bias=10",
            Fault("signal", "AIRPATH", signal="IntakeManifoldPressure", bias=10.0),
        ),
        ("signal:EEC1:EngineSpeed:noise_std=5", Fault("signal", "EEC1", signal="EngineSpeed", noise_std=5.0)),
        (
            "signal:AIRPATH:IntakeO2Fraction:stuck=true",
            Fault("signal", "AIRPATH", signal="IntakeO2Fraction", stuck=True),
        ),
    ],
)
def test_valid_command_line_faults_parse(codec: Codec, text: str, expected: Fault) -> None:
    assert parse_cli_fault(text, codec) == expected


def test_a_fault_is_active_in_its_half_open_window(codec: Codec) -> None:
    fault = parse_cli_fault("drop:EEC1:start_s=1:end_s=2", codec)
    assert [fault.active(t) for t in (0.99, 1.0, 1.99, 2.0)] == [False, True, True, False]
    assert parse_cli_fault("drop:EEC1", codec).end_s == math.inf


def test_scenario_faults_list_parses_in_order(tmp_path: Path) -> None:
    data = yaml.safe_load(SCENARIO.read_text())
    data["faults"] = [
        {"type": "drop", "message": "COMBUSTION", "probability": 0.5, "start_s": 1, "end_s": 2},
        {"type": "signal", "message": "AIRPATH", "signal": "IntakeManifoldTemp", "bias": -3},
        {"type": "delay", "message": "SOI_CMD", "delay_s": 0.2},
    ]
    path = tmp_path / "faulty.yaml"
    path.write_text(yaml.safe_dump(data))
    faults = load_scenario(path).faults
    assert [(f.kind, f.message) for f in faults] == [
        ("drop", "COMBUSTION"),
        ("signal", "AIRPATH"),
        ("delay", "SOI_CMD"),
    ]
    assert faults[0].probability == 0.5 and faults[1].bias == -3.0 and faults[2].delay_s == 0.2


BAD = [
    ("explode:COMBUSTION", "type: expected one of drop, delay"),
    ("drop:NOPE", "message: expected a DBC message"),
    ("signal:AIRPATH:NoSuchSignal:bias=1", "signal: expected a measured signal of AIRPATH"),
    ("signal:AIRPATH:bias=1", "signal: expected a measured signal of AIRPATH"),
    ("signal:COMBUSTION:CRC:bias=1", "signal: expected a measured signal of COMBUSTION"),
    ("signal:COMBUSTION:Cylinder:bias=3", "signal: expected a measured signal of COMBUSTION"),
    ("signal:SIM_TRUTH:EGR:bias=0.01", "SIM_TRUTH (none: it carries no measured signal)"),
    ("drop:COMBUSTION:probability=1.5", "probability: expected 0..1, got 1.5"),
    ("drop:COMBUSTION:probability=often", "probability: expected a number in 0..1"),
    ("drop:COMBUSTION:start_s=5:end_s=3", "end_s: expected a time after start_s = 5"),
    ("drop:COMBUSTION:start_s=5:end_s=5", "end_s: expected a time after start_s = 5"),
    ("corrupt_crc:AIRPATH", "corrupt_crc needs an E2E-protected message, but AIRPATH has no CRC"),
    ("corrupt_counter:EEC1", "corrupt_counter needs an E2E-protected message"),
    ("corrupt_counter:COMBUSTION:mode=sideways", "mode: expected one of repeat, jump, got 'sideways'"),
    ("delay:SOI_CMD:delay_s=90", "delay_s: expected 0..60 s, got 90"),
    ("drop:COMBUSTION:delay_s=1", "delay_s: unknown key for a drop fault"),
    ("signal:SOI_CMD:SOI:bias=1", "a signal fault acts on frames the engine sends"),
    ("signal:AIRPATH:IntakeO2Fraction:stuck=maybe", "stuck: expected true or false"),
    ("drop", "expected KIND:MESSAGE"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_command_line_fault_is_one_clear_line_and_exit_2_before_the_bus(
    text: str, message: str, capsys: pytest.CaptureFixture[str], no_bus: None
) -> None:
    assert emulator_cli.main(["--scenario", str(SCENARIO), "--fault", text]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err
    assert text in err  # the entry is named


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"type": "drop"}, "faults[0].message: expected a DBC message"),
        ({"type": "drop", "message": "COMBUSTION", "probability": -0.1}, "faults[0].probability"),
        ({"type": "corrupt_crc", "message": "IC1"}, "faults[0]: corrupt_crc needs an E2E-protected message"),
        ({"type": "drop", "message": "EEC1", "start_s": 3, "end_s": 1}, "faults[0].end_s"),
        ({"type": "signal", "message": "EEC1", "signal": "Nope"}, "faults[0].signal"),
        ({"type": "wobble", "message": "EEC1"}, "faults[0].type"),
        ("drop:EEC1", "faults[0]: expected a mapping"),
    ],
)
def test_bad_scenario_fault_is_one_clear_line_and_exit_2_before_the_bus(
    raw: object, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], no_bus: None
) -> None:
    data = yaml.safe_load(SCENARIO.read_text())
    data["faults"] = [raw]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match=r"faults\[0\]"):
        load_scenario(path)
    assert emulator_cli.main(["--scenario", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err and str(path) in err


def test_parse_fault_raises_fault_error_naming_the_entry(codec: Codec) -> None:
    with pytest.raises(FaultError, match=r"^here\.message: "):
        parse_fault({"type": "drop", "message": "X"}, "here", codec)


def test_python_m_emulator_exits_2_on_a_bad_fault_without_opening_a_bus() -> None:
    """A real process, configured for a hub port nobody listens on: exit 2, not 1 (bus error)."""
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "emulator",
            "--scenario",
            str(SCENARIO),
            "--fault",
            "drop:COMBUSTION:probability=2",
            "-i",
            "socketcand",
            "-c",
            "hil0",
            "--bus-kwargs",
            "host=127.0.0.1",
            "port=9",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --fault drop:COMBUSTION:probability=2")
    assert "probability: expected 0..1, got 2" in lines[0]
