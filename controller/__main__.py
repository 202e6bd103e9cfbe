"""``python -m controller`` / ``maxxforce-controller``: the combustion-phasing controller on a CAN bus.

Nothing here knows about the emulator: the same command runs on ``socketcan can0`` or a USB adapter.
Exit codes: 0 stopped cleanly (with ``--check``: every input is valid), 1 runtime failure (the bus
cannot be opened, the node fails during the run), 2 usage or input error. A runtime failure is one line
``error: ...`` on stderr (the traceback with ``--debug``); the log is flushed and closed, the
``--summary`` file carries an ``error`` field (see :mod:`common.failure`).
With ``--status-fd N`` the node also reports ``ready``, ``done`` and ``error`` as JSON lines on that
descriptor (format: :mod:`common.status`).

:func:`prepare` (validated inputs, no bus) and :meth:`ControllerSetup.node` are what ``main`` runs
before and after opening the bus; the bench's in-process runner uses the same two steps.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import can

from common.failure import close_log, one_line, report_failure
from common.sched import (
    SchedulingError,
    add_scheduling_arguments,
    apply_scheduling,
    check_scheduling,
    usable_cpus,
)
from common.status import StatusFdError, StatusWriter, check_status_fd, report_error
from dbc import Codec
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

from .firing import mismatch_text
from .model import ControlModel, ModelFileError, load_model
from .node import ControllerNode
from .supervisor import ConfigError, ControllerConfig, LawName, load_controller_config

#: The law names the controller accepts (``--law``), in its own order.
LAW_NAMES: tuple[str, ...] = tuple(law.value for law in LawName)


class UsageError(Exception):
    """Bad command-line or file input (exit code 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="maxxforce-controller",
        description="Cylinder-specific CA50 control (adaptive, feedforward or PID) over CAN.",
    )
    parser.add_argument("--law", choices=LAW_NAMES, help="control law (default: config's)")
    parser.add_argument("--model", metavar="FILE", help="model coefficient YAML (default: calibrated model)")
    parser.add_argument(
        "--config", metavar="FILE", help="controller YAML (window, rate, gains, timeouts, address)"
    )
    parser.add_argument("--log", metavar="FILE", help="record every frame seen and sent (python-can format)")
    parser.add_argument("--summary", metavar="FILE", help="write the exit summary as JSON")
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S wall seconds")
    parser.add_argument(
        "--status-fd", type=int, metavar="N", help="write status events as JSON lines to descriptor N"
    )
    parser.add_argument("--debug", action="store_true", help="show the traceback of a runtime failure")
    parser.add_argument(
        "--check", action="store_true", help="check every input (files, options, bus settings) and exit: "
        "0 when valid, 2 with the one-line error; no bus is opened",
    )  # fmt: skip
    add_j1939_arguments(parser, "the controller's (default: the config's j1939.address, else source_address)")
    add_scheduling_arguments(parser, "the controller")
    parser.add_argument(
        "--busy-poll", action="store_true",
        help="poll the bus without sleeping from 1 ms before each COMBUSTION frame is due until it "
        "comes (no wake-up on the frame's path; a few %% of a CPU)",
    )  # fmt: skip
    add_bus_arguments(parser, node=True)
    return parser


def _stderr(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


@dataclass
class ControllerSetup:
    """Everything the controller needs except the bus: validated by :func:`prepare`."""

    config: ControllerConfig
    model: ControlModel
    law: LawName
    bus_config: dict[str, Any]
    busy_poll: bool = False  #: ``--busy-poll`` (see :class:`controller.node.ControllerNode`)

    def node(
        self, bus: Any, *, listener: can.Listener | None = None, stop: threading.Event | None = None
    ) -> ControllerNode:
        """The controller node on ``bus``."""
        return ControllerNode(bus, Codec.default(), self.model, self.config, self.law, listener=listener,
                              stop=stop, j1939=self.config.j1939, busy_poll=self.busy_poll)  # fmt: skip

    def banner(self) -> str:
        """The human line printed when the node starts."""
        return (
            f"controller: law {self.law.value}, model {self.model.source}, "
            f"address 0x{self.config.source_address:02X}, on {describe(self.bus_config)}"
        )

    def ready_fields(self) -> dict[str, Any]:
        """The ``ready`` status event's fields (see :mod:`common.status`)."""
        return {
            "law": self.law.value,
            "bus": describe(self.bus_config),
            "model": str(self.model.source),
            "address": self.config.source_address,
        }


def finish(summary: dict[str, Any], bus: Any) -> dict[str, Any]:
    """The node's summary plus its transport's error counters."""
    summary["transport"] = {
        "send_errors": bus.send_errors,
        "recv_errors": bus.recv_errors,
        "reopens": bus.reopens,
        "frames_malformed": getattr(bus, "frames_malformed", 0),
    }
    return summary


def format_summary(summary: dict[str, Any]) -> str:
    """The human line printed when the node stops (with the firing-order fault when there was one)."""
    line = (
        f"controller: stopped; commands {summary['commands_by_mode']}, "
        f"faults {summary['fault_bits_raised']}, "
        f"e2e rejected {summary['e2e_rejected']}, ignored {summary['frames_ignored']}, "
        f"processing ms {summary['processing_ms']}, engine silent events {summary['engine_silent_events']}"
    )
    if summary.get("j1939"):
        line += f"; j1939: {j1939_line(summary['j1939'])}"
    firing = summary.get("firing_order") or {}
    if firing.get("mismatch"):
        line += f"; FIRING ORDER MISMATCH: {mismatch_text(firing['configured'], firing.get('observed'))}"
    return line


def prepare(args: argparse.Namespace) -> ControllerSetup:
    """Validate every input (no bus is opened).

    :raises UsageError: any bad input; the text names the option or file and what is allowed.
    """
    try:
        config = load_controller_config(args.config)
        config = replace(config, j1939=apply_j1939_arguments(args, config.j1939))
        model_path = args.model or config.model_file
        model = load_model(model_path)
        law = LawName(args.law) if args.law else config.law
        if args.duration is not None and not args.duration > 0:
            raise ConfigError(f"--duration: expected > 0 s, but got {args.duration:g}")
        if args.log:
            check_log_file(args.log)
        if args.summary:
            check_output_file(args.summary, "--summary")
        check_status_fd(getattr(args, "status_fd", None))
        filters = Codec.default().acceptance_filters()
        bus_config = accept_only(resolve_config(args), filters, receive_all=args.receive_all)
        check_scheduling(args.affinity, args.rt_priority)
        if args.busy_poll:
            check_busy_poll(args.affinity)
    except (ConfigError, ModelFileError, BusConfigError, StatusFdError, J1939ArgumentError,
            SchedulingError) as exc:  # fmt: skip
        raise UsageError(str(exc)) from None
    return ControllerSetup(config, model, law, bus_config, busy_poll=args.busy_poll)


def check_busy_poll(affinity: Sequence[int] | None) -> None:
    """``--busy-poll`` needs a second CPU: on one, the polling controller keeps the engine it waits for
    (and everything else) from running.

    :raises ConfigError: the process may use only one CPU (with ``--affinity`` or by its mask).
    """
    cpus = usable_cpus(affinity)
    if cpus < 2:
        raise ConfigError(
            f"--busy-poll: needs at least 2 CPUs, but this process may use {cpus} (on one CPU the "
            "polling controller keeps the engine from running)"
        )


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        setup = prepare(args)
    except UsageError as exc:
        text = one_line(exc)  # the inputs' messages are one line already; this keeps stderr so whatever
        _stderr(f"error: {text}")
        report_error("controller", args.status_fd, text, 2)
        return 2
    if args.check:
        _stderr(f"controller: inputs valid: law {setup.law.value}, model {setup.model.source}")
        return 0
    apply_scheduling(args.affinity, args.rt_priority)
    status = StatusWriter("controller", args.status_fd)
    try:
        bus = ResilientBus(setup.bus_config)
    except TransportError as exc:
        _stderr(f"error: {exc}")
        status.emit("error", message=str(exc), exit_code=1)
        status.close()
        return 1
    stop = stop_on_signals()
    if args.duration is not None:
        timer = threading.Timer(args.duration, stop.set)
        timer.daemon = True
        timer.start()
    listener: FrameLog | None = None
    node: ControllerNode | None = None
    failure: Exception | None = None
    summary: dict[str, Any] | None = None
    start = time.monotonic()
    try:
        listener = open_log(args.log, clock="wall") if args.log else None  # frames carry wall-clock time
        node = setup.node(bus, listener=listener, stop=stop)
        node.start()  # the address claim settles before the node reports ready
        _stderr(setup.banner())
        status.emit("ready", **setup.ready_fields())
        summary = node.run()
    except Exception as exc:  # the node (a law, the supervisor) failed: the log is kept, the failure reported
        failure = exc
    finally:
        failure = close_log(listener, failure)
        bus.shutdown()
    if failure is not None:
        known = finish(_partial_summary(node, time.monotonic() - start), bus)
        if listener is not None:
            known["log"] = listener.describe()
        message = f"controller node failed: {type(failure).__name__}: {one_line(failure)}"
        return report_failure(message, failure, status=status, debug=args.debug, summary_file=args.summary,
                              summary=known)  # fmt: skip
    assert summary is not None
    summary = finish(summary, bus)
    if listener is not None:
        summary["log"] = listener.describe()
    _stderr(format_summary(summary))
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    status.emit("done", summary=summary)
    status.close()
    return 0


def _partial_summary(node: ControllerNode | None, wall_s: float) -> dict[str, Any]:
    """The summary of a node whose run failed (empty when even that fails)."""
    if node is None:
        return {}
    try:
        return node.summary(wall_s)
    except Exception:
        return {}


if __name__ == "__main__":
    raise SystemExit(main())
