"""``python -m emulator`` / ``maxxforce-emulator``: the engine process on a CAN bus.

Exit codes: 0 done, 1 runtime failure (e.g. the bus cannot be opened), 2 usage or input error.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import can

from dbc import Codec
from transport import (
    BusConfigError,
    ResilientBus,
    TransportError,
    add_bus_arguments,
    check_log_file,
    check_output_file,
    describe,
    resolve_config,
    stop_on_signals,
)

from .config import EngineFileError, load_engine_file
from .faults import FaultError, FaultInjector, parse_cli_fault
from .node import EngineNode, SimMode
from .plant import Engine, NoiseConfig, SensorBias
from .plant.errors import PlantInputError
from .scenario import ScenarioError, load_scenario


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="maxxforce-emulator",
        description="Emulate a Navistar Maxxforce 13 engine (plus combustion analyser) on a CAN bus.",
    )
    parser.add_argument("--scenario", required=True, metavar="FILE", help="scenario YAML (see scenarios/)")
    parser.add_argument("--engine", metavar="FILE", help="engine configuration YAML (default: shipped)")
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
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="inject a fault, KIND:MESSAGE[:SIGNAL][:key=value...] (repeatable; see emulator/faults.py)",
    )
    add_bus_arguments(parser)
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
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        plant_cfg, ecu = load_engine_file(args.engine)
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
        engine = Engine(plant_cfg, seed=seed, noise=noise, bias=bias)
        if args.log:
            check_log_file(args.log)
        if args.summary:
            check_output_file(args.summary, "--summary")
        codec = Codec.default()
        faults = list(scenario.faults) + [parse_cli_fault(text, codec) for text in args.fault]
        injector = FaultInjector(codec, tuple(faults), seed=seed) if faults else None
        config = resolve_config(args)
    except (ScenarioError, EngineFileError, UsageError, PlantInputError, FaultError, BusConfigError) as exc:
        _stderr(f"error: {exc}")
        return 2

    try:
        bus = ResilientBus(config)
    except TransportError as exc:
        _stderr(f"error: {exc}")
        return 1
    stop = stop_on_signals()
    listener = can.Logger(args.log) if args.log else None
    progress = (lambda t, d: _stderr(f"emulator: t = {t:6.1f} / {d:.1f} s")) if args.progress else None
    node = EngineNode(
        bus,
        codec,
        engine,
        scenario,
        ecu,
        mode=SimMode[args.mode.upper()],
        time_scale=time_scale,
        duration_s=args.duration,
        listener=listener,
        stop=stop,
        progress=progress,
        faults=injector,
    )
    _stderr(f"emulator: {scenario.name} on {describe(config)}, {args.mode}, seed {seed}")
    try:
        summary = node.run()
    finally:
        if listener is not None:
            listener.stop()
        bus.shutdown()
    summary["scenario"] = scenario.name
    summary["stopped_early"] = stop.is_set()
    _stderr(format_summary(summary))
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
