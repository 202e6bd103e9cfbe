"""The two nodes as the bench drives them: their command lines, and node processes that report
readiness, progress and their end on the status channel (:mod:`common.status`), never through
human text.

The bench is the only package that imports both nodes (``tests/test_architecture.py``); what it
needs to know about them (the law names, how their inputs are validated) comes from the nodes
themselves, not from copies.
"""

from __future__ import annotations

import argparse
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import controller.__main__ as controller_cli
import emulator.__main__ as emulator_cli
from common.status import StatusFormatError, parse_status_line

__all__ = ["LAW_NAMES", "NodeProcess", "RunError", "RunSpec", "prepare_nodes", "show_progress"]

#: The controller's law names (``--law``), from the controller itself.
LAW_NAMES: tuple[str, ...] = controller_cli.LAW_NAMES
LOG_NAME = "bus.blf"
READY_TIMEOUT_S = 30.0  #: wall seconds a node may take from start to its ``ready`` event
STOP_GRACE_S = 10.0  #: wall seconds a node may take to stop after SIGINT before it is killed


class RunError(Exception):
    """A node of the run failed; ``exit_code`` is its exit code (2: its input was bad)."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


@dataclass(frozen=True)
class RunSpec:
    """One run of a scenario with a law: what both nodes are told, whatever runs them.

    :param duration_s: simulated seconds (default: the scenario's ``duration_s``).
    """

    scenario: Path
    law: str
    out: Path
    mode: str = "lockstep"
    engine_file: str | None = None
    model_file: str | None = None
    controller_config: str | None = None
    seed: int | None = None
    duration_s: float | None = None
    extra_emulator_args: tuple[str, ...] = ()
    log_name: str = LOG_NAME  #: the bus log's file name in ``out`` (its extension picks the format)
    extra_controller_args: tuple[str, ...] = ()

    @property
    def log(self) -> Path:
        return self.out / self.log_name

    def controller_argv(self, outputs: bool = True) -> list[str]:
        """``python -m controller`` arguments, without the bus and the status channel (and without
        the output files when not ``outputs``)."""
        argv = ["--law", self.law] + (["--summary", str(self.out / "controller.json")] if outputs else [])
        argv += ["--model", self.model_file] if self.model_file else []
        argv += ["--config", self.controller_config] if self.controller_config else []
        return argv + list(self.extra_controller_args)

    def emulator_argv(self, outputs: bool = True) -> list[str]:
        """``python -m emulator`` arguments, without the bus and the status channel (and without
        the output files when not ``outputs``)."""
        argv = ["--scenario", str(self.scenario), "--mode", self.mode]
        argv += ["--log", str(self.log), "--summary", str(self.out / "emulator.json")] if outputs else []
        argv += ["--engine", self.engine_file] if self.engine_file else []
        argv += ["--seed", str(self.seed)] if self.seed is not None else []
        argv += ["--duration", str(self.duration_s)] if self.duration_s is not None else []
        return argv + list(self.extra_emulator_args)


def prepare_nodes(
    spec: RunSpec, *, outputs: bool = True
) -> tuple[emulator_cli.EmulatorSetup, controller_cli.ControllerSetup]:
    """Both nodes' inputs, parsed and checked by the nodes' own parsers and checks, no bus opened
    (``outputs=False``: without the output files, e.g. before the output directory exists).

    :raises RunError: exit code 2 and the node's own one-line message for any bad input.
    """
    try:
        emu = emulator_cli.prepare(_parse(emulator_cli.build_parser(), spec.emulator_argv(outputs)))
        ctrl = controller_cli.prepare(_parse(controller_cli.build_parser(), spec.controller_argv(outputs)))
    except (emulator_cli.UsageError, controller_cli.UsageError) as exc:
        raise RunError(str(exc), 2) from None
    return emu, ctrl


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    try:
        return parser.parse_args(argv)
    except SystemExit:  # argparse has written its usage line and reason to stderr
        raise RunError(f"{parser.prog}: bad arguments: {' '.join(argv)}", 2) from None


def show_progress(stream: TextIO | None, t_s: float, duration_s: float) -> None:
    """Simulated time on a terminal (one line, rewritten), else one line every 5 simulated s."""
    if stream is None:
        return
    line = f"emulator: t = {t_s:6.1f} / {duration_s:.1f} s"
    if stream.isatty():
        stream.write("\r" + line)
    elif round(t_s) % 5 == 0:
        stream.write(line + "\n")
    stream.flush()


class NodeProcess:
    """``python -m MODULE ARGS --status-fd N`` with its status channel read in a thread.

    :param name: ``"emulator"`` or ``"controller"`` (also the module).
    :param on_progress: called with (simulated s, duration s) for each ``progress`` event.
    :param cwd: the node's working directory (default: ours).
    """

    def __init__(
        self,
        name: str,
        args: list[str],
        *,
        env: dict[str, str] | None = None,
        on_progress: Callable[[float, float], None] | None = None,
        cwd: str | Path | None = None,
    ) -> None:
        self.name = name
        self.stderr_lines: list[str] = []
        self.events: dict[str, dict[str, Any]] = {}
        self._queue: queue.Queue[dict[str, Any]] = queue.Queue()
        self._on_progress = on_progress
        read_fd, write_fd = os.pipe()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", name, *args, "--status-fd", str(write_fd)],
                pass_fds=(write_fd,), stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                env={**(env or os.environ), "PYTHONUNBUFFERED": "1"}, cwd=cwd,
            )  # fmt: skip
        except BaseException:
            os.close(read_fd)
            raise
        finally:
            os.close(write_fd)  # the child holds the only write end: end of file when it exits
        self._status = threading.Thread(target=self._read_status, args=(read_fd,), daemon=True)
        self._stderr = threading.Thread(target=self._read_stderr, daemon=True)
        self._status.start()
        self._stderr.start()

    def _read_status(self, fd: int) -> None:
        with os.fdopen(fd, "r", encoding="utf-8") as stream:
            for line in stream:
                try:
                    event = parse_status_line(line)
                except StatusFormatError as exc:
                    event = {"event": "error", "message": str(exc), "exit_code": 1, "bad_line": True}
                if event["event"] == "progress" and self._on_progress is not None:
                    self._on_progress(float(event["t_s"]), float(event["duration_s"]))
                self._queue.put(event)

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.stderr_lines.append(line.rstrip("\n"))

    def _take(self, timeout_s: float) -> dict[str, Any] | None:
        try:
            event = self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None
        self.events[event["event"]] = event
        return event

    def _why(self) -> str:
        if "error" in self.events:
            return str(self.events["error"]["message"])
        self._stderr.join(1.0)
        return " | ".join(self.stderr_lines[-3:]) or "no output"

    def wait_for(
        self,
        event: str,
        timeout_s: float | None = READY_TIMEOUT_S,
        *,
        watch: Callable[[], None] | None = None,
    ) -> dict[str, Any]:
        """Block until the node reports ``event``; returns it.

        :param timeout_s: wall seconds (``None``: no limit).
        :param watch: called every 50 ms while waiting; may raise (e.g. when another node died).
        :raises RunError: the node reported an error, exited first, or ``timeout_s`` passed.
        """
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            if watch is not None:
                watch()
            got = self._take(0.05)
            if got is not None:
                if got["event"] == event:
                    return got
                if got["event"] == "error":
                    code = int(got.get("exit_code", 1))
                    raise RunError(f"{self.name}: {got['message']}", code)
                continue
            if self.proc.poll() is not None:
                self._status.join(2.0)  # whatever it wrote before it exited
                if not self._queue.empty():
                    continue
                code = self.proc.returncode
                stage = "before it was ready" if "ready" not in self.events else f"before '{event}'"
                raise RunError(f"{self.name} exited {stage} (exit {code}): {self._why()}", code or 1)
            if deadline is not None and time.monotonic() > deadline:
                raise RunError(f"{self.name}: no '{event}' within {timeout_s:g} s: {self._why()}", 1)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def check_alive(self) -> None:
        """:raises RunError: the node has exited."""
        if self.proc.poll() is not None:
            self._stderr.join(1.0)
            raise RunError(
                f"{self.name} died during the run (exit {self.proc.returncode}): {self._why()}",
                self.proc.returncode or 1,
            )

    def stop(self, grace_s: float = STOP_GRACE_S) -> int:
        """SIGINT (the node stops cleanly and flushes its log), kill after ``grace_s``; the exit code.
        A node that reported ``done`` is first given ``grace_s`` to exit on its own."""
        if "done" in self.events:
            try:
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                pass
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._stderr.join(2.0)
        self._status.join(2.0)
        while self._take(0.0) is not None:
            pass
        return self.proc.returncode

    def write_log(self, path: Path) -> None:
        """The node's human stderr text, as a file."""
        path.write_text("\n".join(self.stderr_lines) + "\n", encoding="utf-8")
