"""`hil` on the host: a short end-to-end run over the embedded hub, and clear errors for bad input."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from bench.cli import main

ROOT = Path(__file__).resolve().parents[2]
CASE2 = str(ROOT / "scenarios" / "case2.yaml")


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_hil_run_over_the_embedded_hub_records_scores_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "bench.cli", "run", CASE2, "--law", "feedforward", "--duration", "2",
         "--out", str(out)],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "socketcand hil0 @ 127.0.0.1" in proc.stderr  # no vcan0 here: the bench started a hub
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "case2-ca50-step" and metrics["law"] == "feedforward"
    assert {row["cylinder"] for row in metrics["rows"]} == set(range(1, 7))
    assert "phase cyl  settle" in proc.stdout and "plots:" in proc.stdout
    for name in ("bus.blf", "ca50.png", "soi_cyl1.png", "pim.png", "emulator.json", "controller.json"):
        assert (out / name).stat().st_size > 0, name


def test_a_missing_scenario_is_a_one_line_error_with_exit_code_2(tmp_path: Path, capsys) -> None:
    code = main(["run", str(tmp_path / "nope.yaml"), "--law", "adaptive", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().splitlines() == [f"error: {tmp_path / 'nope.yaml'}: no such scenario file"]
    assert not (tmp_path / "o").exists()


def test_an_unknown_law_is_a_usage_error_with_exit_code_2(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "bench.cli", "run", CASE2, "--law", "bogus", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "argument --law: invalid choice: 'bogus'" in proc.stderr and "Traceback" not in proc.stderr


def test_a_bus_that_cannot_be_opened_is_a_clear_error(tmp_path: Path, capsys) -> None:
    port = _closed_port()
    code = main(
        ["run", CASE2, "--law", "adaptive", "--out", str(tmp_path / "o"),
         "-i", "socketcand", "-c", "hil0", "--bus-kwargs", "host=127.0.0.1", f"port={port}"]
    )  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith(f"error: bus: cannot open socketcand hil0 @ 127.0.0.1:{port}")


def test_score_of_a_missing_log_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    assert main(["score", str(tmp_path / "none.blf")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'none.blf'}: no such log file"


def test_score_of_a_corrupt_log_is_a_one_line_usage_error(tmp_path: Path, capsys) -> None:
    log = tmp_path / "bus.blf"
    log.write_bytes(b"not a BLF file")
    assert main(["score", str(log)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {log}: cannot read the log: ")


def test_score_next_to_a_run_json_that_is_not_an_object_is_a_one_line_usage_error(
    tmp_path: Path, capsys
) -> None:
    log = tmp_path / "bus.asc"
    log.write_text("", encoding="utf-8")
    (tmp_path / "run.json").write_text("[1, 2]", encoding="utf-8")
    assert main(["score", str(log)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {tmp_path / 'run.json'}: expected a JSON object, but got list"
    (tmp_path / "run.json").write_text("{", encoding="utf-8")
    assert main(["score", str(log)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {tmp_path / 'run.json'}: not a run description: ")


def test_score_of_a_log_without_frames_is_a_one_line_usage_error_and_writes_nothing(
    tmp_path: Path, capsys
) -> None:
    log = tmp_path / "bus.asc"
    log.write_text("", encoding="utf-8")
    out = tmp_path / "scored"
    assert main(["score", str(log), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {log}: no frames; a score needs the COMBUSTION frames of a run"]
    assert not out.exists() and not (tmp_path / "metrics.json").exists()


def test_score_of_a_log_without_combustion_frames_is_a_one_line_usage_error(tmp_path: Path, capsys) -> None:
    import can

    from dbc import Codec

    codec = Codec()
    airpath = {"IntakeManifoldPressure": 200.0, "IntakeManifoldTemp": 300.0, "IntakeO2Fraction": 0.2,
               "ExhaustO2Fraction": 0.1, "EquivalenceRatio": 0.7}  # fmt: skip
    log = tmp_path / "bus.asc"
    with can.Logger(str(log)) as logger:
        for i in range(3):
            logger.on_message_received(codec.encode("AIRPATH", airpath, timestamp=0.1 * i))
    assert main(["score", str(log)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"error: {log}: no COMBUSTION frames in its 3 frames (AIRPATH 3)")
    assert not (tmp_path / "metrics.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bus.asc"]


def test_run_with_an_out_that_cannot_be_created_is_a_one_line_usage_error(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    out = blocker / "run"
    assert main(["run", CASE2, "--law", "pid", "--in-process", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: --out {out}: cannot create the output directory: Not a directory"


def test_hil_sweep_help_and_bad_points_go_to_the_sweeps_own_parser(capsys) -> None:
    import pytest

    with pytest.raises(SystemExit) as info:
        main(["sweep", "--help"])
    assert info.value.code == 0 and "usage: hil sweep" in capsys.readouterr().out
    assert main(["sweep", "--points", "0", "--out", "/tmp/unused-sweep"]) == 2
    assert "points: expected 1..10000, got 0" in capsys.readouterr().err


def test_in_process_with_realtime_is_a_usage_error_with_exit_code_2(tmp_path: Path, capsys) -> None:
    code = main(["run", CASE2, "--law", "pid", "--in-process", "--mode", "realtime", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --mode realtime:")


def test_in_process_with_a_bus_option_is_a_usage_error_with_exit_code_2(tmp_path: Path, capsys) -> None:
    code = main(["run", CASE2, "--law", "pid", "--in-process", "-i", "socketcan", "-c", "vcan0",
                 "--out", str(tmp_path)])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "bus options" in err[0]


@pytest.mark.parametrize("option", [["--fd"], ["--data-bitrate", "2000000"], ["-b", "500000"]])
def test_in_process_with_any_python_can_bus_option_is_a_usage_error(tmp_path: Path, capsys, option) -> None:
    code = main(["run", CASE2, "--law", "pid", "--in-process", *option, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "bus options" in err[0]
    assert not (tmp_path / "o").exists()


def test_studies_with_a_sweep_that_is_not_one_is_a_usage_error_before_any_run(tmp_path: Path, capsys) -> None:
    code = main(["studies", "--sweep", str(tmp_path / "none"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --sweep:")
    assert not (tmp_path / "o").exists()


def _record_runner(monkeypatch, module: str, function: str, page: str) -> list[bool]:
    import importlib

    seen: list[bool] = []

    def fake(out, **kwargs) -> None:
        seen.append(kwargs["in_process"])
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / page).write_text("table\n", encoding="utf-8")

    monkeypatch.setattr(importlib.import_module(module), function, fake)
    return seen


def test_paper_runs_lockstep_in_process_unless_processes_or_realtime_is_asked(
    tmp_path: Path, monkeypatch
) -> None:
    seen = _record_runner(monkeypatch, "bench.paper", "run_paper", "paper.md")
    assert main(["paper", "--out", str(tmp_path / "a")]) == 0
    assert main(["paper", "--processes", "--out", str(tmp_path / "b")]) == 0
    assert main(["paper", "--mode", "realtime", "--out", str(tmp_path / "c")]) == 0
    assert seen == [True, False, False]


def test_studies_run_in_process_unless_processes_is_asked(tmp_path: Path, monkeypatch) -> None:
    seen = _record_runner(monkeypatch, "bench.studies", "run_studies", "studies.md")
    assert main(["studies", "--out", str(tmp_path / "a")]) == 0
    assert main(["studies", "--processes", "--out", str(tmp_path / "b")]) == 0
    assert seen == [True, False]


def test_hil_sweep_and_calibrate_errors_are_error_lines_like_the_rest_of_hil(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    assert main(["sweep", "--points", "1", "--out", str(blocker / "sweep")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {blocker / 'sweep'}: cannot create the output directory: Not a directory"]
    assert main(["calibrate", str(tmp_path / "none"), "--out", str(tmp_path / "m.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "none" in err[0]


def test_hil_debug_shows_the_traceback_of_sweep_and_calibrate_errors(tmp_path: Path, capsys) -> None:
    for argv in (["sweep", "--points", "0", "--out", str(tmp_path / "o")],
                 ["calibrate", str(tmp_path / "none"), "--out", str(tmp_path / "m.yaml")]):  # fmt: skip
        assert main(argv) == 2
        plain = capsys.readouterr().err
        assert main(["--debug", *argv]) == 2
        debug = capsys.readouterr().err
        assert plain.startswith("error: ") and plain.count("\n") == 1 and "Traceback" not in plain
        assert debug.startswith(plain + "Traceback (most recent call last):")


def test_the_calibration_modules_keep_their_own_program_names(tmp_path: Path, capsys) -> None:
    from bench.calibration import fit, sweep

    names = ((sweep, "python -m bench.calibration.sweep"), (fit, "python -m bench.calibration.fit"))
    for module, name in names:
        with pytest.raises(SystemExit):
            module.main(["--help"])
        assert capsys.readouterr().out.startswith(f"usage: {name} ")
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    assert capsys.readouterr().out.startswith("usage: hil calibrate ")
    assert sweep.main(["--points", "0", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("error: points: ")


def test_score_with_a_missing_model_file_is_a_one_line_usage_error_naming_where_it_came_from(
    tmp_path: Path, capsys
) -> None:
    """The true states are drawn in the model's coordinates: --model, else run.json's, else the default."""
    log = tmp_path / "bus.asc"
    log.write_text("", encoding="utf-8")
    missing = tmp_path / "none.yaml"
    assert main(["score", str(log), "--model", str(missing)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --model: ") and str(missing) in err[0]
    (tmp_path / "run.json").write_text(json.dumps({"model": str(missing)}), encoding="utf-8")
    assert main(["score", str(log)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {tmp_path / 'run.json'}: ") and str(missing) in err[0]


def test_hil_run_passes_rt_priority_and_busy_poll_to_the_nodes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "bench.cli", "run", CASE2, "--mode", "realtime", "--duration", "1",
         "--rt-priority", "10", "--busy-poll", "--out", str(out)],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    if proc.returncode == 2 and "SCHED_FIFO is not permitted" in proc.stderr:
        pytest.skip("SCHED_FIFO is not permitted here")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads((out / "controller.json").read_text())["busy_poll"] is True


def test_hil_run_refuses_rt_priority_in_process_with_one_line(tmp_path: Path, capsys) -> None:
    code = main(["run", CASE2, "--in-process", "--rt-priority", "10", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "--rt-priority, --busy-poll: only with the nodes as processes" in err[0]


def test_hil_run_with_an_rt_priority_out_of_range_exits_2_before_any_process(tmp_path: Path, capsys) -> None:
    code = main(["run", CASE2, "--rt-priority", "0", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "--rt-priority: expected 1..99, but got 0" in err
    assert not (tmp_path / "o").exists()
