"""``python -m controller``: a failure of the node during the run is one error line, an ``error``
status event and exit code 1, with the log flushed and the summary written."""

from __future__ import annotations

import json
import os
from pathlib import Path

import can
import pytest

import controller.__main__ as controller_cli
from common.status import parse_status_line
from dbc import Codec

AIRPATH = {"IntakeManifoldPressure": 200.0, "IntakeManifoldTemp": 300.0, "IntakeO2Fraction": 0.2,
           "ExhaustO2Fraction": 0.1, "EquivalenceRatio": 0.7}  # fmt: skip


class _Bus:
    """Hands out a few AIRPATH frames, then nothing; has what the node uses of ResilientBus."""

    send_errors = recv_errors = reopens = 0

    def __init__(self) -> None:
        codec = Codec()
        self.inbox = [codec.encode("AIRPATH", AIRPATH, timestamp=0.01 * i) for i in range(10)]
        self.closed = False

    def send(self, msg: can.Message) -> bool:
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.inbox.pop(0) if self.inbox else None

    def shutdown(self) -> None:
        self.closed = True


@pytest.mark.parametrize("debug", [False, True])
def test_a_node_failure_mid_run_keeps_the_log_writes_the_summary_and_reports_one_error_line(
    tmp_path: Path, capsys, monkeypatch, debug: bool
) -> None:
    buses: list[_Bus] = []
    monkeypatch.setattr(controller_cli, "ResilientBus", lambda config: buses.append(_Bus()) or buses[-1])
    real_on_frame, seen = controller_cli.ControllerNode.on_frame, [0]

    def on_frame(self, msg: can.Message) -> None:
        real_on_frame(self, msg)  # logged first
        seen[0] += 1
        if seen[0] == 5:
            raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(controller_cli.ControllerNode, "on_frame", on_frame)
    log, summary_file = tmp_path / "controller.blf", tmp_path / "controller.json"
    read_fd, write_fd = os.pipe()
    argv = ["--log", str(log), "--summary", str(summary_file), "--status-fd", str(write_fd)]
    assert controller_cli.main(argv + (["--debug"] if debug else [])) == 1
    with os.fdopen(read_fd, "r", encoding="utf-8") as stream:
        events = [parse_status_line(line) for line in stream]
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert errors == ["error: controller node failed: ZeroDivisionError: float division by zero"]
    assert ("Traceback" in err) is debug
    assert [e["event"] for e in events] == ["ready", "error"]
    assert events[-1]["message"] == errors[0].removeprefix("error: ") and events[-1]["exit_code"] == 1
    summary = json.loads(summary_file.read_text(encoding="utf-8"))
    assert summary["error"] == events[-1]["message"] and summary["frames_received"] == {"AIRPATH": 5}
    assert "transport" in summary
    airpath = Codec.default().spec("AIRPATH").frame_id
    with can.LogReader(str(log)) as reader:  # flushed and closed (the address claim is in it too)
        assert [m.arbitration_id for m in reader].count(airpath) == 5
    assert buses[0].closed
