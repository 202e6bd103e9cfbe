"""``python -m emulator`` command line: usage errors, SIGINT during a realtime run, and lockstep
determinism of an emulator and a controller process over the embedded hub (readiness and the end of
a run from the status channel, as the bench reads them)."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import can
import pytest

import emulator.__main__ as emulator_cli
from bench.nodes import NodeProcess
from bench.run import bus_args
from common.status import parse_status_line
from dbc import Codec
from emulator.plant import Engine
from emulator.plant.errors import PlantInputError
from tests.emulator.conftest import Commander, FakeBus
from tests.helpers import combustion_rows

REPO = Path(__file__).resolve().parents[2]
SCENARIO = str(REPO / "scenarios" / "case1.yaml")


def test_time_scale_with_lockstep_is_a_usage_error_exit_2(capsys, monkeypatch) -> None:
    monkeypatch.setattr(emulator_cli, "ResilientBus", lambda config: pytest.fail("bus opened"))
    assert emulator_cli.main(["--scenario", SCENARIO, "--mode", "lockstep", "--time-scale", "2"]) == 2
    assert "--time-scale" in capsys.readouterr().err


def test_log_file_with_an_unknown_extension_is_a_usage_error_exit_2(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    monkeypatch.setattr(emulator_cli, "ResilientBus", lambda config: pytest.fail("bus opened"))
    assert emulator_cli.main(["--scenario", SCENARIO, "--log", str(tmp_path / "run.xyz")]) == 2
    err = capsys.readouterr().err
    assert "--log" in err and ".blf" in err and ".asc" in err


def test_log_file_in_a_missing_directory_is_a_usage_error_exit_2(tmp_path: Path, capsys) -> None:
    assert emulator_cli.main(["--scenario", SCENARIO, "--log", str(tmp_path / "no" / "run.asc")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize("extension", [".asc", ".blf"])
def test_sigint_during_a_realtime_run_stops_cleanly_flushes_the_log_and_prints_the_summary(
    hub_config: dict, tmp_path: Path, extension: str
) -> None:
    log = tmp_path / f"run{extension}"
    node = NodeProcess(
        "emulator", ["--scenario", SCENARIO, "--mode", "realtime", "--log", str(log)] + bus_args(hub_config)
    )
    try:
        node.wait_for("ready")
        time.sleep(1.0)  # some simulated time on the bus
    finally:
        code = node.stop()
    err = "\n".join(node.stderr_lines)
    assert code == 0, err
    assert "Traceback" not in err
    assert "emulator: realtime" in err and "engine cycles" in err
    assert node.events["done"]["summary"]["stopped_early"] is True
    with can.LogReader(str(log)) as reader:
        frames = list(reader)
    assert len(frames) > 50  # about 1 s of cyclic traffic at least
    names = {Codec.default().name_of(m.arbitration_id) for m in frames}
    assert {"EEC1", "COMBUSTION"} <= names


def _lockstep_run(hub_config: dict, tmp_path: Path, tag: str) -> list[tuple[int, int, float, float]]:
    log = tmp_path / f"{tag}.asc"
    controller = NodeProcess("controller", bus_args(hub_config))
    try:
        controller.wait_for("ready")
        emulator = NodeProcess(
            "emulator",
            ["--scenario", SCENARIO, "--mode", "lockstep", "--duration", "2", "--seed", "7"]
            + ["--log", str(log), *bus_args(hub_config)],
        )
        emulator.wait_for("done", timeout_s=60)
        assert emulator.stop() == 0
    finally:
        controller.stop()
    return combustion_rows(log)


def test_two_lockstep_runs_with_the_same_seed_give_identical_combustion_values(
    hub_config: dict, tmp_path: Path
) -> None:
    first = _lockstep_run(hub_config, tmp_path, "a")
    second = _lockstep_run(hub_config, tmp_path, "b")
    assert len(first) >= 6 * 15
    commanded_soi = {soi for cyl, cycle, _, soi in first if cycle >= 3}
    assert len(commanded_soi) > 1, "the controller did not act (constant SOI)"
    assert first == second


class _Bus(FakeBus):
    """The fake bus behind ``python -m emulator`` in this process (answers COMBUSTION with SOI_CMD)."""

    def __init__(self) -> None:
        super().__init__(responder=Commander(Codec.default()))
        self.closed = False

    def shutdown(self) -> None:
        self.closed = True


def _status_events(read_fd: int) -> list[dict]:
    with os.fdopen(read_fd, "r", encoding="utf-8") as stream:
        return [parse_status_line(line) for line in stream]


@pytest.mark.parametrize("debug", [False, True])
def test_a_plant_failure_mid_run_keeps_the_log_writes_the_summary_and_reports_one_error_line(
    tmp_path: Path, capsys, monkeypatch, debug: bool
) -> None:
    buses: list[_Bus] = []
    monkeypatch.setattr(emulator_cli, "ResilientBus", lambda config: buses.append(_Bus()) or buses[-1])
    real_advance, calls = Engine.advance, [0]

    def advance(self: Engine, dt: float) -> None:
        calls[0] += 1
        if calls[0] > 400:  # about a second into the run
            raise PlantInputError("speed_rpm: expected 600..2200 rpm, got 9999.0")
        real_advance(self, dt)

    monkeypatch.setattr(Engine, "advance", advance)
    log, summary_file = tmp_path / "run.blf", tmp_path / "emulator.json"
    read_fd, write_fd = os.pipe()
    argv = ["--scenario", SCENARIO, "--mode", "lockstep", "--duration", "5", "--log", str(log),
            "--summary", str(summary_file), "--status-fd", str(write_fd)]  # fmt: skip
    argv += ["--debug"] if debug else []
    assert emulator_cli.main(argv) == 1
    events = _status_events(read_fd)
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith("error: plant failed at t = ")
    assert errors[0].endswith(": speed_rpm: expected 600..2200 rpm, got 9999.0")
    assert ("Traceback" in err) is debug
    assert [e["event"] for e in events if e["event"] != "progress"] == ["ready", "error"]
    assert events[-1]["message"] == errors[0].removeprefix("error: ") and events[-1]["exit_code"] == 1
    summary = json.loads(summary_file.read_text(encoding="utf-8"))
    assert summary["error"] == events[-1]["message"] and summary["scenario"] == "case1-boost-step"
    assert 0.5 < summary["sim_time_s"] < 5
    codec = Codec.default()
    with can.LogReader(str(log)) as reader:  # flushed and closed: every frame the node sent is in it
        logged = [codec.name_of(m.arbitration_id) for m in reader if not m.is_rx]
    sent = [codec.name_of(m.arbitration_id) for m in buses[0].sent]
    assert len(sent) > 100 and logged == sent
    assert buses[0].closed
