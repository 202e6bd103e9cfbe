"""``hil run``: the emulator and the controller as two processes on one bus, recorded and scored.

The bus is the user's python-can configuration when given; otherwise ``socketcan vcan0`` when it
exists, else an embedded hub this process starts on a free loopback port. The emulator records
every frame of the run (its own and everything it receives) into ``DIR/bus.blf`` (Vector BLF,
read and written by python-can), stamped with simulated time. The controller is started first and
must report that its bus is open before the emulator starts.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from transport import describe, hub_config, vcan_available
from transport.hub import Hub

from .plots import plot_run
from .score import load_run, score, write_metrics

LOG_NAME = "bus.blf"
READY_TIMEOUT_S = 30.0


class RunError(Exception):
    """A process of the run failed; ``exit_code`` is its exit code."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


@dataclass(frozen=True)
class RunResult:
    out_dir: Path
    log: Path
    metrics: dict[str, Any]
    plots: list[Path]
    emulator: dict[str, Any]
    controller: dict[str, Any]


def bus_args(config: dict[str, Any]) -> list[str]:
    """python-can configuration -> the nodes' command-line options."""
    args = ["--interface", str(config["interface"])]
    if config.get("channel") is not None:
        args += ["--channel", str(config["channel"])]
    if config.get("bitrate"):
        args += ["--bitrate", str(config["bitrate"])]
    extra = {k: v for k, v in config.items() if k not in {"interface", "channel", "bitrate"}}
    if extra:
        args += ["--bus-kwargs", *(f"{k}={v}" for k, v in sorted(extra.items()))]
    return args


def default_bus(hub_holder: list[Hub]) -> dict[str, Any]:
    """vcan0 when this machine has it, else a freshly started embedded hub."""
    if vcan_available("vcan0"):
        return {"interface": "socketcan", "channel": "vcan0"}
    hub = Hub(port=0).start()
    hub_holder.append(hub)
    return hub_config(hub.port)


def _pump(stream: TextIO, sink: list[str], on_line: Any = None) -> threading.Thread:
    def run() -> None:
        for line in stream:
            sink.append(line.rstrip("\n"))
            if on_line is not None:
                on_line(line.rstrip("\n"))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def run_scenario(
    scenario_path: str | Path,
    law: str,
    out_dir: str | Path,
    *,
    mode: str = "lockstep",
    bus: dict[str, Any] | None = None,
    engine_file: str | None = None,
    model_file: str | None = None,
    controller_config: str | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    progress: TextIO | None = None,
    extra_emulator_args: list[str] | None = None,
) -> RunResult:
    """Run one scenario end to end and score it (see the module docstring).

    :raises RunError: a process failed (message and its exit code).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    hubs: list[Hub] = []
    config = dict(bus) if bus is not None else default_bus(hubs)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    python = sys.executable
    ctrl_cmd = [python, "-m", "controller", "--law", law, "--summary", str(out / "controller.json")]
    ctrl_cmd += (["--model", model_file] if model_file else []) + (
        ["--config", controller_config] if controller_config else []
    )
    ctrl_cmd += bus_args(config)
    emu_cmd = [
        python, "-m", "emulator", "--scenario", str(scenario_path), "--mode", mode,
        "--log", str(out / LOG_NAME), "--summary", str(out / "emulator.json"), "--progress",
    ]  # fmt: skip
    emu_cmd += (["--engine", engine_file] if engine_file else []) + (
        ["--seed", str(seed)] if seed is not None else []
    )
    emu_cmd += (["--duration", str(duration_s)] if duration_s is not None else []) + (
        extra_emulator_args or []
    )
    emu_cmd += bus_args(config)
    ctrl_lines: list[str] = []
    emu_lines: list[str] = []
    ready = threading.Event()
    controller = subprocess.Popen(
        ctrl_cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env
    )
    emulator: subprocess.Popen[str] | None = None
    try:
        _pump(
            controller.stderr,
            ctrl_lines,
            lambda line: ready.set() if line.startswith("controller: law ") else None,
        )  # type: ignore[arg-type]
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not ready.wait(0.05):
            if controller.poll() is not None or time.monotonic() > deadline:
                code = controller.poll()
                raise RunError(
                    f"controller failed to start (exit {code}): " + " | ".join(ctrl_lines[-3:]), code or 1
                )
        if progress is not None:
            progress.write(
                f"hil: bus {describe(config)}; controller up ({law}); starting emulator ({mode})\n"
            )

        tty = progress is not None and progress.isatty()

        def show(line: str) -> None:
            if progress is None or not line.startswith("emulator: t ="):
                return
            if tty:
                progress.write("\r" + line)
            elif round(float(line.split()[3])) % 5 == 0:  # "emulator: t = 15.0 / 20.0 s"
                progress.write(line + "\n")
            progress.flush()

        emulator = subprocess.Popen(
            emu_cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env
        )
        pump = _pump(emulator.stderr, emu_lines, show)  # type: ignore[arg-type]
        while emulator.poll() is None:
            if controller.poll() is not None:
                _stop(emulator)
                raise RunError(
                    f"controller died during the run (exit {controller.returncode}): "
                    + " | ".join(ctrl_lines[-3:]),
                    controller.returncode or 1,
                )
            time.sleep(0.05)
        pump.join(2.0)
        if tty and progress is not None:
            progress.write("\n")
        if emulator.returncode != 0:
            raise RunError(
                f"emulator failed (exit {emulator.returncode}): " + " | ".join(emu_lines[-3:]),
                emulator.returncode,
            )
    finally:
        if emulator is not None:
            _stop(emulator)  # first: it writes the log
        _stop(controller)
        for hub in hubs:
            hub.stop()
    (out / "emulator.log").write_text("\n".join(emu_lines) + "\n", encoding="utf-8")
    (out / "controller.log").write_text("\n".join(ctrl_lines) + "\n", encoding="utf-8")
    if controller.returncode not in (0, -signal.SIGINT):
        raise RunError(f"controller exited with {controller.returncode}: " + " | ".join(ctrl_lines[-3:]), 1)
    emulator_summary = json.loads((out / "emulator.json").read_text(encoding="utf-8"))
    controller_summary = json.loads((out / "controller.json").read_text(encoding="utf-8"))
    name = emulator_summary.get("scenario", Path(scenario_path).stem)
    metrics, plots = score_log(out / LOG_NAME, out, scenario=name, law=law)
    (out / "run.json").write_text(
        json.dumps({"scenario": name, "law": law, "mode": mode, "bus": describe(config)}, indent=2) + "\n",
        encoding="utf-8",
    )
    return RunResult(out, out / LOG_NAME, metrics, plots, emulator_summary, controller_summary)


def _stop(proc: subprocess.Popen[str], grace_s: float = 10.0) -> None:
    """SIGINT (the nodes stop cleanly and flush their logs), then kill after ``grace_s``."""
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def score_log(
    log: str | Path, out_dir: str | Path, *, scenario: str, law: str
) -> tuple[dict[str, Any], list[Path]]:
    """Score a log and draw its plots into ``out_dir``; returns (metrics document, plot paths)."""
    run = load_run(log)
    doc = score(run, scenario, law)
    write_metrics(doc, out_dir)
    return doc, plot_run(run, out_dir)


def format_table(doc: dict[str, Any]) -> str:
    """The score table printed after a run."""
    lines = [
        f"{doc['scenario']} / {doc['law']}",
        "phase cyl  settle  ss_err_min  ss_err_max  overshoot",
    ]
    for row in doc["rows"]:
        settle = "-" if row["settle_cycles"] is None else str(row["settle_cycles"])

        def num(v: float | None) -> str:
            return "      -" if v is None else f"{v:7.3f}"

        lines.append(
            f"{row['phase']:5d} {row['cylinder']:3d}  {settle:>6}  {num(row['ss_err_min']):>10}  "
            f"{num(row['ss_err_max']):>10}  {num(row['overshoot']):>9}"
        )
    return "\n".join(lines)
