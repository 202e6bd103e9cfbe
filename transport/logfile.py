"""The one place that opens a frame log: python-can's writer for the file's extension, anchored at the
wall clock.

Every log of the project (the nodes' ``--log``, ``hil run``'s bus log, the in-process runner's,
a sweep point's) is opened by :func:`open_log`. A log is stamped with wall-clock time (s since the
Unix epoch) so that ASC and BLF viewers, MF4 tools and can-utils see ordinary timestamps:

- ``clock="sim"``: the frames carry simulated time (s, 0 at the start of the run, as the emulator
  stamps them); the log writes ``start_unix_s + t``, i.e. the simulated spacing, starting at the
  wall-clock time the log was opened.
- ``clock="wall"``: the frames already carry wall-clock time (a bus's receive time, ``time.time()``
  for own frames, as the controller stamps them); the log writes them unchanged.

``start_unix_s`` (:attr:`FrameLog.start_unix_s`) is what a run's JSON summary records
(:meth:`FrameLog.describe`). Readers work on relative time: :mod:`bench.buslog` subtracts the first
frame's timestamp.

MF4 (``.mf4``) needs asammdf, the optional extra ``mf4`` (``pip install 'maxxforce-hil[mf4]'``);
:func:`check_log_file` says so in one line before a run starts.
"""

from __future__ import annotations

import importlib.util
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

import can
from can.io.logger import MESSAGE_WRITERS

from .bus import BusConfigError, check_output_file

__all__ = ["MF4_EXTRA", "FrameLog", "check_log_file", "open_log"]

#: The optional dependency group (pyproject.toml) that brings MF4 support.
MF4_EXTRA = "mf4"

Clock = Literal["sim", "wall"]


def _suffix(path: str | Path) -> str:
    """The format suffix of a log name, lower case (``run.MF4`` -> ``.mf4``)."""
    return Path(path).suffix.lower()


def check_log_file(path: str | Path, option: str = "--log") -> None:
    """A log path python-can can write here (known extension, its library installed, existing directory).

    :raises BusConfigError: naming ``option`` and the allowed extensions, the extra to install or the
        missing directory.
    """
    suffix = _suffix(path)
    if suffix not in MESSAGE_WRITERS:
        raise BusConfigError(
            f"{option}: expected a file ending in one of {', '.join(sorted(MESSAGE_WRITERS))}, but got {path}"
        )
    if suffix == ".mf4" and importlib.util.find_spec("asammdf") is None:
        raise BusConfigError(
            f"{option} {path}: MF4 logs need asammdf, the extra {MF4_EXTRA!r}: "
            f"pip install 'maxxforce-hil[{MF4_EXTRA}]'"
        )
    check_output_file(str(path), option)


class FrameLog(can.Listener):
    """A python-can log writer whose timestamps are anchored at the wall clock (see the module docstring).

    :param path: log file; python-can picks the format from its extension.
    :param clock: ``"sim"`` (frames carry simulated time, s from 0) or ``"wall"`` (already wall time).
    :param start_unix_s: the wall-clock time simulated time 0 is written at (default: now, taken
        after the writer is created, so that no frame lies before the file's own start).
    """

    def __init__(self, path: str | Path, *, clock: Clock = "sim", start_unix_s: float | None = None) -> None:
        if clock not in ("sim", "wall"):
            raise ValueError(f"clock: expected 'sim' or 'wall', but got {clock!r}")
        self.path = Path(path)
        self.clock: Clock = clock
        self._writer = can.Logger(str(path))
        self.start_unix_s = time.time() if start_unix_s is None else float(start_unix_s)
        self._offset_s = self.start_unix_s if clock == "sim" else 0.0
        self.frames = 0

    def on_message_received(self, msg: can.Message) -> None:
        """Write one frame at ``offset + msg.timestamp`` (the frame itself is not changed)."""
        self.frames += 1
        if self._offset_s:
            msg = _shifted(msg, self._offset_s)
        self._writer.on_message_received(msg)

    def stop(self) -> None:
        """Flush and close the file (idempotent as python-can's writers are)."""
        self._writer.stop()

    def describe(self) -> dict[str, Any]:
        """The log's entry in a run's JSON summary: file, start (Unix s and UTC ISO 8601), clock."""
        return {
            "file": str(self.path),
            "start_unix_s": round(self.start_unix_s, 6),
            "start_utc": datetime.fromtimestamp(self.start_unix_s, UTC).isoformat(timespec="microseconds"),
            "clock": self.clock,
        }


def _shifted(msg: can.Message, offset_s: float) -> can.Message:
    """A copy of ``msg`` with ``offset_s`` added to its timestamp (a node may still hold the original)."""
    return can.Message(
        timestamp=float(msg.timestamp) + offset_s, arbitration_id=msg.arbitration_id,
        is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
        is_error_frame=msg.is_error_frame, channel=msg.channel, dlc=msg.dlc, data=bytes(msg.data),
        is_fd=msg.is_fd, is_rx=msg.is_rx, bitrate_switch=msg.bitrate_switch,
        error_state_indicator=msg.error_state_indicator, check=False,
    )  # fmt: skip


def open_log(path: str | Path, *, clock: Clock = "sim", start_unix_s: float | None = None) -> FrameLog:
    """Open a frame log (see :class:`FrameLog`); the caller stops it (flush and close)."""
    return FrameLog(path, clock=clock, start_unix_s=start_unix_s)
