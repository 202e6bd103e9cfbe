"""``python -m controller`` / ``maxxforce-controller``: the combustion-phasing controller on a CAN bus.

Nothing here knows about the emulator: the same command runs on ``socketcan can0`` or a USB adapter.
Exit codes: 0 stopped cleanly, 1 runtime failure (bus), 2 usage or input error.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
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

from .model import ModelFileError, load_model
from .node import ControllerNode
from .supervisor import ConfigError, LawName, load_controller_config


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="maxxforce-controller",
        description="Cylinder-specific CA50 control (adaptive, feedforward or PID) over CAN.",
    )
    parser.add_argument(
        "--law", choices=[law.value for law in LawName], help="control law (default: config's)"
    )
    parser.add_argument("--model", metavar="FILE", help="model coefficient YAML (default: calibrated model)")
    parser.add_argument(
        "--config", metavar="FILE", help="controller YAML (window, rate, gains, timeouts, address)"
    )
    parser.add_argument("--log", metavar="FILE", help="record every frame seen and sent (python-can format)")
    parser.add_argument("--summary", metavar="FILE", help="write the exit summary as JSON")
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S wall seconds")
    add_bus_arguments(parser)
    return parser


def _stderr(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        config = load_controller_config(args.config)
        model_path = args.model or config.model_file
        model = load_model(model_path)
        law = LawName(args.law) if args.law else config.law
        if args.duration is not None and not args.duration > 0:
            raise ConfigError(f"--duration: expected > 0 s, but got {args.duration:g}")
        if args.log:
            check_log_file(args.log)
        if args.summary:
            check_output_file(args.summary, "--summary")
        bus_config = resolve_config(args)
    except (ConfigError, ModelFileError, BusConfigError) as exc:
        _stderr(f"error: {exc}")
        return 2
    try:
        bus = ResilientBus(bus_config)
    except TransportError as exc:
        _stderr(f"error: {exc}")
        return 1
    stop = stop_on_signals()
    if args.duration is not None:
        timer = threading.Timer(args.duration, stop.set)
        timer.daemon = True
        timer.start()
    listener = can.Logger(args.log) if args.log else None
    node = ControllerNode(bus, Codec.default(), model, config, law, listener=listener, stop=stop)
    _stderr(
        f"controller: law {law.value}, model {model.source}, address 0x{config.source_address:02X}, "
        f"on {describe(bus_config)}"
    )
    try:
        summary = node.run()
    finally:
        if listener is not None:
            listener.stop()
        bus.shutdown()
    summary["transport"] = {
        "send_errors": bus.send_errors,
        "recv_errors": bus.recv_errors,
        "reopens": bus.reopens,
    }
    _stderr(
        f"controller: stopped; commands {summary['commands_by_mode']}, "
        f"faults {summary['fault_bits_raised']}, "
        f"e2e rejected {summary['e2e_rejected']}, ignored {summary['frames_ignored']}, "
        f"processing ms {summary['processing_ms']}, engine silent events {summary['engine_silent_events']}"
    )
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
