"""Both real nodes in one process, lockstep, on an in-memory bus: no OS processes, no threads, and a
result that depends only on the inputs (seed included).

How it works. :class:`MemoryBus` is one node's end of a two-node bus: ``send`` puts a copy of the
frame (``is_rx`` set, as a receiver sees it) into the other end's queue, ``recv`` takes the next
frame of its own queue and never blocks. A node does not receive its own frames (python-can's
``receive_own_messages=False``, SocketCAN's default), and frames keep their send order.

The engine node (:class:`emulator.node.EngineNode`) drives the run. In lockstep it reads the bus
only before a cylinder's injection: it flushes what it queued and drains the bus. The engine's end
pumps the controller first: every ``recv`` there runs :meth:`controller.node.ControllerNode.poll`
until the controller's queue is empty, so the controller has handled every engine frame sent so far,
and its SOI_CMD frames are in the engine's queue, before the engine looks. A command that is not
there then will never come; the wall-clock bound on the engine's wait for a command
(``EcuConfig.lockstep_wait_s``) is therefore 0 in process. Everything else (the plant, the
scheduler, the intake, the faults, the laws, the supervisor) is the nodes' own code, configured by
their own command-line parsers from the same arguments a process run passes
(:class:`bench.nodes.RunSpec`).

Why not python-can's ``virtual`` interface: its channels are process-wide by name (two runs in one
process would hear each other unless every run picks a fresh name), its ``recv`` waits on a queue
meant for another thread, and with one thread the controller must be pumped anyway; the pair here
is private to one run and has the same delivery rules (no own frames unless asked, send order).

Compared with two processes in lockstep, the run is the same as long as no wait of the process run
runs out; the bus log differs only in where the received SOI_CMD frames sit between engine frames.
Realtime runs need the wall clock and two processes; this runner is lockstep only.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from typing import Any, TextIO

import can

import controller.__main__ as controller_cli
import emulator.__main__ as emulator_cli
from common.failure import EXIT_FAILURE, one_line
from transport import open_log

from .nodes import RunError, RunSpec, prepare_nodes, show_progress

#: What the nodes' banners and ``ready`` fields name as their bus in process.
MEMORY_BUS = {"interface": "memory", "channel": "in-process"}


class MemoryBus:
    """One end of an in-memory bus between two nodes (see the module docstring).

    Has what the nodes use of :class:`transport.ResilientBus`: ``send``, ``recv``, ``shutdown`` and
    the error counters (always 0: nothing here can fail). ``before_recv`` runs first in every
    ``recv`` (the in-process runner pumps the controller there).
    """

    def __init__(self, channel: str) -> None:
        self.channel = channel
        self.peer: MemoryBus | None = None
        self.before_recv: Callable[[], None] | None = None
        self.sent = 0
        self.send_errors = 0
        self.recv_errors = 0
        self.reopens = 0
        self.last_error = ""
        self._inbox: deque[can.Message] = deque()

    def send(self, msg: can.Message) -> bool:
        """Deliver a copy of ``msg`` to the other end; always ``True``."""
        assert self.peer is not None, "MemoryBus.send: no peer (use memory_bus_pair)"
        self.peer._inbox.append(
            can.Message(
                timestamp=msg.timestamp, arbitration_id=msg.arbitration_id, is_extended_id=msg.is_extended_id,
                is_remote_frame=msg.is_remote_frame, is_error_frame=msg.is_error_frame, dlc=msg.dlc,
                data=bytes(msg.data), is_rx=True, channel=self.peer.channel,
            )
        )  # fmt: skip
        self.sent += 1
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """The next frame for this end, or ``None`` at once when there is none (never waits)."""
        if self.before_recv is not None:
            self.before_recv()
        return self._inbox.popleft() if self._inbox else None

    def pending(self) -> int:
        """Frames waiting at this end."""
        return len(self._inbox)

    def shutdown(self) -> None:
        self._inbox.clear()


def memory_bus_pair(peer: str = "controller") -> tuple[MemoryBus, MemoryBus]:
    """Two connected ends: (engine end, the other end, channel ``peer``)."""
    engine, other = MemoryBus("engine"), MemoryBus(peer)
    engine.peer, other.peer = other, engine
    return engine, other


@contextlib.contextmanager
def _stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """SIGINT and SIGTERM set ``stop`` for the duration (main thread only), then the old handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class _ControllerFailed(Exception):
    """An exception of the controller node while the engine node pumps it (``cause``)."""

    def __init__(self, cause: Exception) -> None:
        super().__init__(str(cause))
        self.cause = cause


def _setups(spec: RunSpec) -> tuple[emulator_cli.EmulatorSetup, controller_cli.ControllerSetup]:
    """Both nodes' inputs as the nodes check them, on the memory bus (lockstep only)."""
    emu, ctrl = prepare_nodes(spec)
    if emu.mode.name != "LOCKSTEP":
        raise RunError("in process: only --mode lockstep (realtime needs two processes on a bus)", 2)
    return (dataclasses.replace(emu, bus_config=MEMORY_BUS), dataclasses.replace(ctrl, bus_config=MEMORY_BUS))


def run_in_process(spec: RunSpec, *, progress: TextIO | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run ``spec`` in this process; writes the log and both summaries (and ``emulator.log``,
    ``controller.log``) into ``spec.out`` as a process run does. Returns (emulator summary,
    controller summary).

    :raises RunError: bad input (exit code 2); a node failed during the run (exit code 1, one line
        naming the node and what failed, the log flushed and closed).
    :raises KeyboardInterrupt: SIGINT or SIGTERM stopped the run; log and summaries are written.
    """
    emu_setup, ctrl_setup = _setups(spec)
    spec.out.mkdir(parents=True, exist_ok=True)
    engine_bus, ctrl_bus = memory_bus_pair()
    stop = threading.Event()
    controller = ctrl_setup.node(ctrl_bus, stop=stop)

    def pump() -> None:
        try:
            while controller.poll(0.0):
                pass
        except Exception as exc:  # told apart from the engine's own failures below
            raise _ControllerFailed(exc) from exc

    engine_bus.before_recv = pump
    listener = open_log(spec.log, clock="sim")
    engine = emu_setup.node(
        engine_bus,
        listener=listener,
        stop=stop,
        progress=lambda t_s, d_s: show_progress(progress, t_s, d_s),
        ecu=dataclasses.replace(emu_setup.ecu, lockstep_wait_s=0.0),
    )
    controller.j1939_clock = engine.j1939_now  # J1939 timing (the 250 ms claim) in simulated time
    start = time.perf_counter()
    with _stop_on_signals(stop):
        try:
            emu_summary = engine.run()
            pump()  # the controller sees the run's last frames, as a process would
        except _ControllerFailed as exc:
            cause = exc.cause
            text = f"controller: controller node failed: {type(cause).__name__}: {one_line(cause)}"
            raise RunError(text, EXIT_FAILURE) from cause
        except Exception as exc:  # the plant or the engine node (the log is closed below)
            raise RunError(f"emulator: {emulator_cli.failure_text(exc, engine)}", EXIT_FAILURE) from exc
        finally:
            listener.stop()
    if progress is not None and progress.isatty():
        progress.write("\n")
    emu_summary = emu_setup.finish(emu_summary, stop.is_set())
    emu_summary["log"] = listener.describe()
    ctrl_summary = controller_cli.finish(controller.summary(time.perf_counter() - start), ctrl_bus)
    for name, summary, text in (
        ("emulator", emu_summary, f"{emu_setup.banner()}\n{emulator_cli.format_summary(emu_summary)}"),
        ("controller", ctrl_summary, f"{ctrl_setup.banner()}\n{controller_cli.format_summary(ctrl_summary)}"),
    ):
        (spec.out / f"{name}.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        (spec.out / f"{name}.log").write_text(text + "\n", encoding="utf-8")
    if stop.is_set():
        raise KeyboardInterrupt
    return emu_summary, ctrl_summary
