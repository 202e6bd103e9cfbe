"""``python -m emulator`` command line: usage errors, SIGINT during a realtime run, and lockstep
determinism of an emulator and a controller process over the embedded hub (readiness and the end of
a run from the status channel, as the bench reads them)."""

from __future__ import annotations

import time
from pathlib import Path

import can
import pytest

import emulator.__main__ as emulator_cli
from bench.nodes import NodeProcess
from bench.run import bus_args
from dbc import Codec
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
