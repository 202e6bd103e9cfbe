"""The in-process runner: both real nodes in one process on an in-memory bus, lockstep.

It must score as the two-process lockstep run does, be deterministic for a seed, start no process,
and keep its log on a signalled stop.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import can
import pytest
import yaml

from bench.inprocess import MemoryBus, memory_bus_pair
from bench.run import RunError, run_scenario
from tests.helpers import combustion_rows

ROOT = Path(__file__).resolve().parents[2]
CASE2 = ROOT / "scenarios" / "case2.yaml"
CASE1 = ROOT / "scenarios" / "case1.yaml"


def scores(doc: dict[str, Any]) -> dict[str, float | int | None]:
    """Every score of a metrics document (CAD or cycles), keyed by where it is; frame counts left out."""
    out: dict[str, float | int | None] = {}
    for row in doc["rows"]:
        for key, value in row.items():
            out[f"row {row['phase']}/{row['cylinder']} {key}"] = value
    for phase in doc["summary"]["phases"]:
        for key, value in phase.items():
            out[f"phase {phase['phase']} {key}"] = value
    for cyl, value in doc["summary"]["whole_run_err_std"].items():
        out[f"whole-run std {cyl}"] = value
    return out


def _noisy_scenario(tmp_path: Path) -> Path:
    doc = yaml.safe_load(CASE2.read_text(encoding="utf-8"))
    doc["noise"] = {"ca50_meas_std": 0.5, "ca50_ccv_std": 0.3}
    path = tmp_path / "noisy.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_a_frame_sent_on_one_end_arrives_at_the_other_end_only_as_a_received_copy() -> None:
    engine, ctrl = memory_bus_pair()
    sent = can.Message(arbitration_id=0x0CFF2000, data=bytes(range(8)), is_extended_id=True)
    assert engine.send(sent)
    assert engine.recv(0.0) is None  # no own frames
    got = ctrl.recv(0.0)
    assert got is not None and got is not sent
    assert got.is_rx and bytes(got.data) == bytes(range(8)) and got.arbitration_id == 0x0CFF2000


def test_the_memory_bus_keeps_the_send_order_and_never_waits() -> None:
    engine, ctrl = memory_bus_pair()
    for i in range(5):
        ctrl.send(can.Message(arbitration_id=i, data=[i], is_extended_id=True))
    start = time.perf_counter()
    assert [engine.recv(1.0).arbitration_id for _ in range(5)] == list(range(5))  # type: ignore[union-attr]
    assert engine.recv(1.0) is None
    assert time.perf_counter() - start < 0.5


def test_the_memory_bus_runs_its_hook_before_each_receive() -> None:
    bus = MemoryBus("engine")
    calls: list[int] = []
    bus.before_recv = lambda: calls.append(1)
    bus.recv(0.0)
    bus.recv(0.0)
    assert calls == [1, 1]


def test_an_in_process_run_scores_as_the_two_process_run_within_0_01_cad(
    hub_config: dict, tmp_path: Path
) -> None:
    in_process = run_scenario(CASE2, "adaptive", tmp_path / "ip", duration_s=4, in_process=True)
    processes = run_scenario(CASE2, "adaptive", tmp_path / "pr", duration_s=4, bus=hub_config)
    assert processes.emulator["missed_commands"] == {}  # no wait of the process run ran out
    a, b = scores(in_process.metrics), scores(processes.metrics)
    assert a.keys() == b.keys() and len(a) > 6 * 5
    for key, value in a.items():
        other = b[key]
        if isinstance(value, float) and isinstance(other, float):
            assert abs(value - other) <= 0.01, (key, value, other)
        else:
            assert value == other, (key, value, other)


def test_two_in_process_runs_with_the_same_seed_record_the_same_combustion(tmp_path: Path) -> None:
    scenario = _noisy_scenario(tmp_path)
    first = run_scenario(scenario, "adaptive", tmp_path / "a", duration_s=3, seed=5, in_process=True)
    second = run_scenario(scenario, "adaptive", tmp_path / "b", duration_s=3, seed=5, in_process=True)
    rows = combustion_rows(first.log)
    assert len(rows) >= 6 * 25
    assert rows == combustion_rows(second.log)


def test_the_seed_changes_an_in_process_run_with_noise(tmp_path: Path) -> None:
    scenario = _noisy_scenario(tmp_path)
    first = run_scenario(scenario, "adaptive", tmp_path / "a", duration_s=2, seed=5, in_process=True)
    other = run_scenario(scenario, "adaptive", tmp_path / "b", duration_s=2, seed=6, in_process=True)
    assert combustion_rows(first.log) != combustion_rows(other.log)


def test_an_in_process_run_starts_no_process_and_writes_what_a_process_run_writes(
    tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("a process was started"))
    result = run_scenario(CASE2, "feedforward", tmp_path, duration_s=2, in_process=True)
    for name in ("bus.blf", "metrics.json", "emulator.json", "controller.json", "emulator.log",
                 "controller.log", "run.json", "ca50.png"):  # fmt: skip
        assert (tmp_path / name).stat().st_size > 0, name
    assert json.loads((tmp_path / "run.json").read_text())["runner"] == "in-process"
    assert result.controller["commands_by_mode"] and result.emulator["commands_accepted"] > 0


def test_bad_controller_input_in_process_is_a_run_error_with_exit_code_2(tmp_path: Path) -> None:
    model = tmp_path / "model.yaml"
    model.write_text("not: [a, model\n", encoding="utf-8")
    with pytest.raises(RunError) as info:
        run_scenario(CASE2, "adaptive", tmp_path / "o", model_file=str(model), in_process=True)
    assert info.value.exit_code == 2 and str(model) in str(info.value) and "\n" not in str(info.value)


def test_realtime_in_process_is_a_run_error_with_exit_code_2(tmp_path: Path) -> None:
    with pytest.raises(RunError) as info:
        run_scenario(CASE2, "adaptive", tmp_path, mode="realtime", in_process=True)
    assert info.value.exit_code == 2 and "lockstep" in str(info.value)


def test_sigint_during_an_in_process_run_keeps_the_log_and_the_summaries(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "bench.cli", "run", str(CASE1), "--law", "adaptive", "--in-process",
         "--duration", "3600", "--out", str(out)],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (out / "bus.blf").exists():  # the log is opened just before the run starts
            assert proc.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130 and "Traceback" not in err
    summary = json.loads((out / "emulator.json").read_text())
    assert summary["stopped_early"] is True and summary["sim_time_s"] > 1.0
    rows = combustion_rows(out / "bus.blf")
    assert len(rows) == summary["frames_sent"]["COMBUSTION"]  # every frame sent is in the log


def test_a_plant_failure_in_process_is_a_one_line_run_error_with_exit_code_1_and_keeps_the_log(
    tmp_path: Path, monkeypatch
) -> None:
    from emulator.plant import Engine
    from emulator.plant.errors import PlantInputError

    real_advance, calls = Engine.advance, [0]

    def advance(self: Engine, dt: float) -> None:
        calls[0] += 1
        if calls[0] > 400:
            raise PlantInputError("speed_rpm: expected 600..2200 rpm, got 9999.0")
        real_advance(self, dt)

    monkeypatch.setattr(Engine, "advance", advance)
    out = tmp_path / "run"
    with pytest.raises(RunError) as info:
        run_scenario(CASE2, "adaptive", out, in_process=True, duration_s=5)
    message = str(info.value)
    assert info.value.exit_code == 1 and "\n" not in message
    assert message.startswith("emulator: plant failed at t = ") and message.endswith("got 9999.0")
    assert len(combustion_rows(out / "bus.blf")) > 6  # flushed and closed


def test_a_controller_failure_in_process_is_a_one_line_run_error_naming_the_controller(
    tmp_path: Path, monkeypatch
) -> None:
    from controller.node import ControllerNode

    def on_frame(self, msg: can.Message) -> None:
        raise KeyError("x1")

    monkeypatch.setattr(ControllerNode, "on_frame", on_frame)
    with pytest.raises(RunError) as info:
        run_scenario(CASE2, "adaptive", tmp_path / "run", in_process=True, duration_s=2)
    assert info.value.exit_code == 1
    assert str(info.value) == "controller: controller node failed: KeyError: 'x1'"
