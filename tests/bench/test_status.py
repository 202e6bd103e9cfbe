"""The nodes' status channel (``--status-fd``, JSON lines, :mod:`common.status`) and how the bench
uses it: readiness, progress and the end of a run are events, never parsed human text."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import controller.__main__ as controller_cli
import emulator.__main__ as emulator_cli
from bench.cli import build_parser
from bench.nodes import NodeProcess, RunError
from bench.run import bus_args, run_scenario
from common.status import VERSION, StatusFormatError, StatusWriter, parse_status_line
from controller.supervisor import LawName

ROOT = Path(__file__).resolve().parents[2]
CASE2 = str(ROOT / "scenarios" / "case2.yaml")


def _lines(fd: int) -> list[str]:
    with os.fdopen(fd, "r", encoding="utf-8") as stream:
        return stream.read().splitlines()


def test_each_event_is_one_json_line_with_version_node_and_event() -> None:
    read_fd, write_fd = os.pipe()
    writer = StatusWriter("controller", write_fd)
    writer.emit("ready", law="adaptive", bus="socketcan vcan0")
    writer.emit("done", summary={"commands_by_mode": {}})
    writer.close()
    lines = _lines(read_fd)
    assert len(lines) == 2
    first = parse_status_line(lines[0])
    assert first == {"v": VERSION, "node": "controller", "event": "ready", "law": "adaptive",
                     "bus": "socketcan vcan0"}  # fmt: skip
    assert json.loads(lines[1])["summary"] == {"commands_by_mode": {}}


def test_an_unknown_event_is_refused_by_the_writer() -> None:
    with pytest.raises(ValueError, match="event"):
        StatusWriter("emulator", None).emit("started")


@pytest.mark.parametrize(
    "line",
    ['{"v": 2, "node": "emulator", "event": "ready"}', "emulator: t = 1.0 / 2.0 s", "[1]",
     '{"v": 1, "node": "hub", "event": "ready"}'],
)  # fmt: skip
def test_a_reader_rejects_what_is_not_a_version_1_status_object(line: str) -> None:
    with pytest.raises(StatusFormatError):
        parse_status_line(line)


def test_a_node_whose_status_reader_went_away_keeps_running() -> None:
    read_fd, write_fd = os.pipe()
    os.close(read_fd)
    writer = StatusWriter("emulator", write_fd)
    writer.emit("progress", t_s=1.0, duration_s=2.0)  # broken pipe: no exception
    writer.emit("progress", t_s=2.0, duration_s=2.0)


@pytest.mark.parametrize("cli", [emulator_cli, controller_cli], ids=["emulator", "controller"])
def test_a_status_fd_that_is_not_open_is_a_usage_error_exit_2(cli, capsys, monkeypatch) -> None:
    monkeypatch.setattr(cli, "ResilientBus", lambda config: pytest.fail("bus opened"))
    read_fd, write_fd = os.pipe()
    os.close(read_fd)
    os.close(write_fd)
    argv = ["--scenario", CASE2] if cli is emulator_cli else []
    assert cli.main([*argv, "--status-fd", str(write_fd)]) == 2
    assert capsys.readouterr().err.strip() == f"error: --status-fd: file descriptor {write_fd} is not open"


def test_the_controller_reports_ready_with_its_law_and_bus_then_done_with_its_summary(
    hub_config: dict,
) -> None:
    node = NodeProcess("controller", ["--law", "feedforward", *bus_args(hub_config)])
    try:
        ready = node.wait_for("ready")
    finally:
        node.stop()
    assert ready["law"] == "feedforward" and ready["bus"].startswith("socketcand hil0 @ 127.0.0.1")
    assert ready["address"] == 0x27
    assert "commands_by_mode" in node.events["done"]["summary"]


def test_the_emulator_reports_progress_in_simulated_time_and_done_with_its_summary(
    hub_config: dict, tmp_path: Path
) -> None:
    seen: list[tuple[float, float]] = []
    summary = tmp_path / "emulator.json"
    node = NodeProcess(
        "emulator",
        ["--scenario", CASE2, "--mode", "realtime", "--duration", "2.5", "--summary", str(summary),
         *bus_args(hub_config)],
        on_progress=lambda t, d: seen.append((t, d)),
    )  # fmt: skip
    try:
        ready = node.wait_for("ready")
        done = node.wait_for("done", timeout_s=60)
    finally:
        node.stop()
    assert ready["scenario"] == "case2-ca50-step" and ready["mode"] == "realtime"
    assert ready["duration_s"] == 2.5
    assert [round(t) for t, _ in seen] == [0, 1, 2] and {d for _, d in seen} == {2.5}
    assert done["summary"] == json.loads(summary.read_text())


def test_a_node_that_exits_before_it_is_ready_is_a_one_line_error_naming_it(tmp_path: Path) -> None:
    model = tmp_path / "broken.yaml"
    model.write_text("coefficients: [1, 2\n", encoding="utf-8")
    node = NodeProcess("controller", ["--model", str(model)])
    with pytest.raises(RunError) as info:
        node.wait_for("ready")
    node.stop()
    message = str(info.value)
    assert info.value.exit_code == 2 and node.events["error"]["exit_code"] == 2  # said on the channel
    assert message.startswith("controller: ") and str(model) in message and "\n" not in message


def test_hil_run_refuses_bad_node_input_with_the_nodes_own_message_before_anything_starts(
    tmp_path: Path, monkeypatch
) -> None:
    import subprocess

    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("a process was started"))
    model = tmp_path / "broken.yaml"
    model.write_text("coefficients: [1, 2\n", encoding="utf-8")
    with pytest.raises(RunError) as info:
        run_scenario(CASE2, "adaptive", tmp_path / "out", model_file=str(model), duration_s=1)
    assert info.value.exit_code == 2 and str(model) in str(info.value)
    assert not (tmp_path / "out").exists()


def test_the_bench_offers_exactly_the_controllers_laws() -> None:
    parser = build_parser()
    run = parser._subparsers._group_actions[0].choices["run"]  # type: ignore[union-attr]
    law = next(a for a in run._actions if a.dest == "law")
    assert tuple(law.choices) == tuple(name.value for name in LawName)
