"""``python -m emulator`` / ``maxxforce-emulator``: the engine process on a CAN bus.

Exit codes: 0 done (with ``--check``: every input is valid), 1 runtime failure (the bus cannot be
opened, the plant or the node fails during the run), 2 usage or input error. A runtime failure is one
line ``error: ...`` on stderr (the traceback with ``--debug``); the log is flushed and closed, the
``--summary`` file carries an ``error`` field (see :mod:`common.failure`).
With ``--status-fd N`` the node also reports ``ready``, ``progress``, ``done`` and ``error`` as JSON
lines on that descriptor (format: :mod:`common.status`).

:func:`prepare` (validated inputs, no bus) and :meth:`EmulatorSetup.node` are what ``main`` runs
before and after opening the bus; the bench's in-process runner uses the same two steps.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from common.failure import close_log, one_line, report_failure
from common.sched import SchedulingError, add_scheduling_arguments, apply_scheduling, check_scheduling
from common.status import StatusFdError, StatusWriter, check_status_fd, report_error
from dbc import Codec
from engines import DEFAULT as DEFAULT_ENGINE
from j1939.cli import J1939ArgumentError, add_j1939_arguments, apply_j1939_arguments, j1939_line
from transport import (
    BusConfigError,
    FrameLog,
    ResilientBus,
    TransportError,
    accept_only,
    add_bus_arguments,
    check_log_file,
    check_output_file,
    describe,
    open_log,
    resolve_config,
    stop_on_signals,
)

from .config import EngineFileError, check_plant_runs, load_engine_file
from .ecu import EcuConfig
from .faults import FaultError, FaultInjector, parse_cli_fault
from .node import EngineNode, SimMode
from .plant import Engine, NoiseConfig, SensorBias
from .plant.errors import PlantError, PlantInputError
from .scenario import Scenario, ScenarioError, load_scenario


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="maxxforce-emulator",
        description="Emulate a Navistar Maxxforce 13 engine (plus combustion analyser) on a CAN bus.",
    )
    parser.add_argument("--scenario", required=True, metavar="FILE", help="scenario YAML (see scenarios/)")
    parser.add_argument(
        "--engine", metavar="NAME|FILE",
        help="a shipped engine (engines/) or an engine file (default: the scenario's, else maxxforce13)",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, help="random seed (default: the scenario's, else 0)")
    parser.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    parser.add_argument("--time-scale", type=float, help="realtime only: 0.5 = half speed (default 1)")
    parser.add_argument("--duration", type=float, metavar="S", help="override the scenario's duration_s")
    parser.add_argument("--log", metavar="FILE", help="record every frame (python-can format by extension)")
    parser.add_argument("--summary", metavar="FILE", help="write the exit summary as JSON")
    parser.add_argument(
        "--progress", action="store_true", help="print simulated time to stderr once a second"
    )
    parser.add_argument(
        "--status-fd", type=int, metavar="N", help="write status events as JSON lines to descriptor N"
    )
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="inject a fault, KIND:MESSAGE[:SIGNAL][:key=value...] (repeatable; see emulator/faults.py)",
    )
    parser.add_argument("--debug", action="store_true", help="show the traceback of a runtime failure")
    parser.add_argument(
        "--check", action="store_true", help="check every input (files, options, bus settings) and exit: "
        "0 when valid, 2 with the one-line error; no bus is opened",
    )  # fmt: skip
    add_j1939_arguments(parser, "the engine's (default: the engine file's ecu.j1939, else 0x00)")
    add_scheduling_arguments(parser, "the emulator")
    add_bus_arguments(parser, node=True)
    return parser


def _stderr(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def format_summary(summary: dict) -> str:
    lines = [
        f"emulator: {summary['mode']} {summary['sim_time_s']:.3f} s simulated "
        f"in {summary['wall_time_s']:.3f} s "
        f"(x{summary['speedup']}), {summary['engine_cycles']} engine cycles",
        f"  sent: {summary['frames_sent']}",
        f"  received: {summary['frames_received']} foreign: {summary['foreign_frames']}",
        f"  SOI_CMD accepted: {summary['commands_accepted']} rejected: {summary['commands_rejected'] or 0} "
        f"adjusted: {summary['command_adjustments'] or 0}",
        f"  missed commands by cylinder: {summary['missed_commands'] or 0}",
        f"  lateness ms: {summary['lateness_ms']}  loop latency ms: {summary['loop_latency_ms']}",
        f"  transport: {summary['transport']}",
    ]
    if summary.get("j1939"):
        lines.append(f"  j1939: {j1939_line(summary['j1939'])}")
    return "\n".join(lines)


@dataclass
class EmulatorSetup:
    """Everything a run needs except the bus: validated by :func:`prepare`."""

    scenario: Scenario
    ecu: EcuConfig
    engine: Engine
    codec: Codec
    faults: FaultInjector | None
    seed: int
    mode: SimMode
    time_scale: float
    duration_s: float | None
    bus_config: dict[str, Any]

    def node(
        self,
        bus: Any,
        *,
        listener: can.Listener | None = None,
        stop: threading.Event | None = None,
        progress: Callable[[float, float], None] | None = None,
        ecu: EcuConfig | None = None,
    ) -> EngineNode:
        """The engine node on ``bus`` (``ecu`` replaces the configured ECU settings)."""
        return EngineNode(
            bus,
            self.codec,
            self.engine,
            self.scenario,
            ecu or self.ecu,
            mode=self.mode,
            time_scale=self.time_scale,
            duration_s=self.duration_s,
            listener=listener,
            stop=stop,
            progress=progress,
            faults=self.faults,
            j1939=(ecu or self.ecu).j1939,
        )

    def banner(self) -> str:
        """The human line printed when the node starts."""
        return (
            f"emulator: {self.scenario.name} on {describe(self.bus_config)}, {self.mode.name.lower()}, "
            f"seed {self.seed}"
        )

    def ready_fields(self) -> dict[str, Any]:
        """The ``ready`` status event's fields (see :mod:`common.status`)."""
        return {
            "scenario": self.scenario.name,
            "engine": self.engine.cfg.name,
            "mode": self.mode.name.lower(),
            "seed": self.seed,
            "duration_s": self.scenario.duration_s if self.duration_s is None else self.duration_s,
            "bus": describe(self.bus_config),
        }

    def finish(self, summary: dict[str, Any], stopped_early: bool) -> dict[str, Any]:
        """The node's summary plus what only the CLI knows (the scenario's name, an early stop)."""
        summary["scenario"] = self.scenario.name
        summary["engine"] = self.engine.cfg.name
        summary["stopped_early"] = stopped_early
        return summary


def prepare(args: argparse.Namespace) -> EmulatorSetup:
    """Validate every input of a run (no bus is opened).

    :raises UsageError: any bad input; the text names the option or file and what is allowed.
    """
    try:
        scenario = load_scenario(args.scenario)
        engine_file = args.engine or scenario.engine_file()
        plant_cfg, ecu = load_engine_file(engine_file)
        if args.mode == "lockstep" and args.time_scale is not None:
            raise UsageError("--time-scale: only for --mode realtime")
        time_scale = 1.0 if args.time_scale is None else args.time_scale
        if not 0.01 <= time_scale <= 100.0:
            raise UsageError(f"--time-scale: expected 0.01..100, but got {time_scale:g}")
        if args.duration is not None and not 0.0 < args.duration <= 36000.0:
            raise UsageError(f"--duration: expected 0..36000 s, but got {args.duration:g}")
        if args.seed is not None and args.seed < 0:
            raise UsageError(f"--seed: expected a non-negative integer, but got {args.seed}")
        seed = args.seed if args.seed is not None else (scenario.seed or 0)
        noise = NoiseConfig(**scenario.noise)
        bias = SensorBias(**scenario.bias)
        check_plant_runs(plant_cfg, ecu, scenario, str(engine_file or DEFAULT_ENGINE))
        engine = Engine(plant_cfg, seed=seed, noise=noise, bias=bias)
        if args.log:
            check_log_file(args.log)
        if args.summary:
            check_output_file(args.summary, "--summary")
        check_status_fd(getattr(args, "status_fd", None))
        ecu = dataclasses.replace(ecu, j1939=apply_j1939_arguments(args, ecu.j1939))
        codec = Codec.default()
        faults = list(scenario.faults) + [parse_cli_fault(text, codec) for text in args.fault]
        injector = FaultInjector(codec, tuple(faults), seed=seed) if faults else None
        config = accept_only(resolve_config(args), codec.acceptance_filters(), receive_all=args.receive_all)
        check_scheduling(args.affinity, args.rt_priority)
    except (ScenarioError, EngineFileError, PlantInputError, FaultError, BusConfigError,
            StatusFdError, J1939ArgumentError, SchedulingError) as exc:  # fmt: skip
        raise UsageError(str(exc)) from None
    return EmulatorSetup(
        scenario, ecu, engine, codec, injector, seed, SimMode[args.mode.upper()], time_scale,
        args.duration, config,
    )  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        setup = prepare(args)
    except UsageError as exc:
        text = one_line(exc)  # the inputs' messages are one line already; this keeps stderr so whatever
        _stderr(f"error: {text}")
        report_error("emulator", args.status_fd, text, 2)
        return 2
    if args.check:
        _stderr(f"emulator: inputs valid: {setup.scenario.name} on engine {setup.engine.cfg.name}")
        return 0
    apply_scheduling(args.affinity, args.rt_priority)
    status = StatusWriter("emulator", args.status_fd)
    try:
        bus = ResilientBus(setup.bus_config)
    except TransportError as exc:
        _stderr(f"error: {exc}")
        status.emit("error", message=str(exc), exit_code=1)
        status.close()
        return 1
    stop = stop_on_signals()
    listener: FrameLog | None = None
    node: EngineNode | None = None

    def progress(t_s: float, duration_s: float) -> None:
        if args.progress:
            _stderr(f"emulator: t = {t_s:6.1f} / {duration_s:.1f} s")
        status.emit("progress", t_s=round(t_s, 6), duration_s=duration_s)

    failure: Exception | None = None
    summary: dict[str, Any] | None = None
    try:
        listener = open_log(args.log, clock="sim") if args.log else None  # sim time from the start
        node = setup.node(bus, listener=listener, stop=stop, progress=progress)
        _stderr(setup.banner())
        status.emit("ready", **setup.ready_fields())
        summary = node.run()
    except Exception as exc:  # the plant or the node failed: the log is kept, the failure reported
        failure = exc
    finally:
        failure = close_log(listener, failure)
        bus.shutdown()
    if failure is not None:
        known = setup.finish(_partial_summary(node), stop.is_set())
        if listener is not None:
            known["log"] = listener.describe()
        return report_failure(failure_text(failure, node), failure, status=status, debug=args.debug,
                              summary_file=args.summary, summary=known)  # fmt: skip
    assert summary is not None
    summary = setup.finish(summary, stop.is_set())
    if listener is not None:
        summary["log"] = listener.describe()
    _stderr(format_summary(summary))
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    status.emit("done", summary=summary)
    status.close()
    return 0


def failure_text(exc: BaseException, node: EngineNode | None) -> str:
    """One line naming what failed: the plant (its message names the input and its range) or the
    engine node (with the exception's type), and the simulated time it got to."""
    where = f" at t = {node.t:.3f} s" if node is not None else ""
    if isinstance(exc, PlantError):
        return f"plant failed{where}: {one_line(exc)}"
    return f"engine node failed{where}: {type(exc).__name__}: {one_line(exc)}"


def _partial_summary(node: EngineNode | None) -> dict[str, Any]:
    """The summary of a node whose run failed (empty when even that fails)."""
    if node is None:
        return {}
    try:
        return node.summary()
    except Exception:
        return {}


if __name__ == "__main__":
    raise SystemExit(main())
