"""``hil run``: the emulator and the controller on one bus, recorded and scored.

Two runners, one result (:class:`RunResult`, the same files in the output directory):

- *processes* (the default of ``hil run``): two OS processes on a real bus. The bus is the user's
  python-can configuration when given; otherwise ``socketcan vcan0`` when it exists, else an
  embedded hub this process starts on a free loopback port. The controller is started first and must
  report ``ready`` on its status channel (:mod:`common.status`) before the emulator starts; the
  emulator's ``progress`` events are shown, its ``done`` event ends the run.
- *in process* (``in_process=True``; lockstep only): both real nodes in this process on an in-memory
  bus (:mod:`bench.inprocess`); deterministic, no processes, faster.

The emulator records every frame of the run (its own and everything it receives) into
``DIR/bus.blf`` (Vector BLF; ``log_name`` picks another python-can format, ``.mf4`` with the extra
``mf4``), simulated time from the wall-clock time the run began (:mod:`transport.logfile`; the start is
in ``run.json``'s ``log``).
"""

from __future__ import annotations

import json
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from controller.model import ControlModel
from transport import describe, hub_config, vcan_available
from transport.hub import Hub

from .buslog import LogFileError
from .nodes import LOG_NAME, NodeProcess, RunError, RunSpec, prepare_nodes, show_progress
from .plots import plot_run
from .score import RunData, load_run, score, write_metrics

__all__ = [
    "LOG_NAME", "NothingToScoreError", "RunError", "RunResult", "bus_args", "format_table", "run_scenario",
    "score_log",
]  # fmt: skip


class NothingToScoreError(LogFileError):
    """A readable log without the COMBUSTION frames a score is made of; one line naming the log."""


@dataclass(frozen=True)
class RunResult:
    out_dir: Path
    log: Path
    metrics: dict[str, Any]
    plots: list[Path]
    emulator: dict[str, Any]
    controller: dict[str, Any]
    wall_time_s: float  #: wall seconds from the first node's start to the end of its run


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
    in_process: bool = False,
    log_name: str = LOG_NAME,
    extra_controller_args: list[str] | None = None,
) -> RunResult:
    """Run one scenario end to end and score it (see the module docstring).

    :param duration_s: simulated seconds (default: the scenario's).
    :param in_process: both nodes in this process (lockstep only; ``bus`` must be ``None``).
    :param log_name: the bus log's file name in ``out_dir`` (default ``bus.blf``; ``.mf4`` needs asammdf).
    :raises RunError: a node failed (its exit code) or an input was bad (exit code 2, before any
        process, bus or output directory).
    """
    out = Path(out_dir)
    spec = RunSpec(
        Path(scenario_path), law, out, mode, engine_file, model_file, controller_config, seed, duration_s,
        tuple(extra_emulator_args or ()), log_name, tuple(extra_controller_args or ()),
    )  # fmt: skip
    _, ctrl = prepare_nodes(spec, outputs=False)  # every input checked by the nodes, before any process/bus
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunError(f"--out {out}: cannot create the output directory: {exc.strerror}", 2) from None
    start = time.perf_counter()
    if in_process:
        if bus is not None:
            raise RunError(f"in process: no bus is used, but got {describe(bus)}", 2)
        from .inprocess import MEMORY_BUS, run_in_process

        if progress is not None:
            progress.write("hil: both nodes in this process on an in-memory bus, lockstep\n")
        emulator_summary, controller_summary = run_in_process(spec, progress=progress)
        bus_text = describe(MEMORY_BUS)
    else:
        emulator_summary, controller_summary, bus_text = _run_processes(spec, bus, progress)
    wall = time.perf_counter() - start
    name = emulator_summary.get("scenario", spec.scenario.stem)
    metrics, plots = score_log(spec.log, out, scenario=name, law=law, model=ctrl.model)
    runner = "in-process" if in_process else "processes"
    meta = {"scenario": name, "law": law, "engine": emulator_summary.get("engine"),
            "model": str(Path(ctrl.model.source).resolve()), "mode": mode, "runner": runner, "bus": bus_text,
            "wall_time_s": round(wall, 3), "log": emulator_summary.get("log")}  # fmt: skip
    (out / "run.json").write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return RunResult(out, spec.log, metrics, plots, emulator_summary, controller_summary, wall)


def _run_processes(
    spec: RunSpec, bus: dict[str, Any] | None, progress: TextIO | None
) -> tuple[dict[str, Any], dict[str, Any], str]:
    """Both nodes as processes on ``bus`` (default: vcan0 or a fresh hub); (emulator summary,
    controller summary, bus description)."""
    hubs: list[Hub] = []
    config = dict(bus) if bus is not None else default_bus(hubs)
    controller = NodeProcess("controller", spec.controller_argv() + bus_args(config))
    emulator: NodeProcess | None = None
    try:
        ready = controller.wait_for("ready")
        if progress is not None:
            progress.write(
                f"hil: bus {ready['bus']}; controller up ({ready['law']}); starting emulator ({spec.mode})\n"
            )
        emulator = NodeProcess(
            "emulator", spec.emulator_argv() + bus_args(config),
            on_progress=lambda t_s, d_s: show_progress(progress, t_s, d_s),
        )  # fmt: skip
        emulator.wait_for("ready")
        done = emulator.wait_for("done", timeout_s=None, watch=controller.check_alive)
        if progress is not None and progress.isatty():
            progress.write("\n")
    finally:
        if emulator is not None:
            emulator.stop()  # first: it writes the log
        controller_code = controller.stop()
        for hub in hubs:
            hub.stop()
        if emulator is not None:
            emulator.write_log(spec.out / "emulator.log")
        controller.write_log(spec.out / "controller.log")
    if controller_code not in (0, -signal.SIGINT):
        last = " | ".join(controller.stderr_lines[-3:])
        raise RunError(f"controller exited with {controller_code}: {last}", 1)
    controller_summary = controller.events.get("done", {}).get("summary")
    if controller_summary is None:  # stopped by a signal before it could report
        controller_summary = json.loads((spec.out / "controller.json").read_text(encoding="utf-8"))
    return done["summary"], controller_summary, describe(config)


def score_log(
    log: str | Path, out_dir: str | Path, *, scenario: str, law: str, model: ControlModel | None = None
) -> tuple[dict[str, Any], list[Path]]:
    """Score a log and draw its plots into ``out_dir`` (created); returns (metrics document, plot paths).

    :param model: the controller's model, for the true states of the plots (``None``: its default).
    :raises LogFileError: the log cannot be read; :class:`NothingToScoreError`: it holds no COMBUSTION
        frame (nothing is written then).
    """
    run = load_run(log, model=model)
    _check_scorable(run, log)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    doc = score(run, scenario, law)
    write_metrics(doc, out_dir)
    return doc, plot_run(run, out_dir)


def _check_scorable(run: RunData, log: str | Path) -> None:
    """A score needs at least one accepted COMBUSTION frame."""
    if run.cylinders:
        return
    counts = run.counts
    if counts.total == 0:
        raise NothingToScoreError(f"{log}: no frames; a score needs the COMBUSTION frames of a run")
    seen = ", ".join(f"{name} {n}" for name, n in sorted(counts.per_message.items())) or "none decoded"
    rejected = sum(counts.e2e_rejected.values())
    dropped = f", {rejected} rejected by E2E" if rejected else ""
    raise NothingToScoreError(
        f"{log}: no COMBUSTION frames in its {counts.total} frames ({seen}{dropped}); "
        "a score needs the COMBUSTION frames of a run"
    )


def format_table(doc: dict[str, Any]) -> str:
    """The score table printed after a run: per phase and cylinder, cycles to stay within ±1 (settle),
    ±0.5 and ±0.1 CAD (- = never), the steady-state band, overshoot, peak |error| (CAD) and IAE
    (CAD x cycles), as :mod:`bench.metrics` defines them."""
    lines = [
        f"{doc['scenario']} / {doc['law']}",
        "phase cyl  settle  0.5cad  0.1cad  ss_err_min  ss_err_max  overshoot   peak      iae",
    ]

    def cycles(v: int | None) -> str:
        return "-" if v is None else str(v)

    def num(v: float | None, width: int = 7, digits: int = 3) -> str:
        return " " * (width - 1) + "-" if v is None else f"{v:{width}.{digits}f}"

    for row in doc["rows"]:
        lines.append(
            f"{row['phase']:5d} {row['cylinder']:3d}  {cycles(row['settle_cycles']):>6}  "
            f"{cycles(row.get('settle_cycles_0p5')):>6}  {cycles(row.get('settle_cycles_0p1')):>6}  "
            f"{num(row['ss_err_min']):>10}  {num(row['ss_err_max']):>10}  {num(row['overshoot']):>9}  "
            f"{num(row.get('peak_err'), 5, 2)}  {num(row.get('iae'), 7, 1)}"
        )
    return "\n".join(lines)
