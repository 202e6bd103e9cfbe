"""The nodes' machine-readable status channel: JSON lines on a file descriptor (``--status-fd N``).

Both node CLIs (``python -m emulator``, ``python -m controller``) accept ``--status-fd N``: an open,
writable file descriptor (a pipe the parent passed with ``subprocess.Popen(pass_fds=...)``) on which
the node writes one JSON object per line, one line per event, flushed at once. The human text on
stderr is unchanged and is for people only; programs read this channel instead.

Every object has:

- ``"v"``: the format version, :data:`VERSION` (1); a reader rejects other versions;
- ``"node"``: ``"emulator"`` or ``"controller"``;
- ``"event"``: one of :data:`EVENTS`.

Events (further keys by event; times in seconds):

- ``ready``: the bus is open and the node is about to serve. Controller: ``law``, ``bus`` (a human
  description of the bus), ``model`` (the model file), ``address`` (its J1939 source address, int).
  Emulator: ``scenario`` (its name), ``mode`` (``lockstep`` or ``realtime``), ``seed`` (int),
  ``duration_s`` (simulated), ``bus``.
- ``progress`` (emulator only, once per simulated second): ``t_s`` (simulated time reached) and
  ``duration_s`` (simulated time of the whole run).
- ``done``: the node stopped cleanly; ``summary`` is the same object as its ``--summary`` file.
- ``error``: the node stops on a failure after ``ready`` or before it (a bus that cannot be
  opened); ``message`` (one line, as on stderr) and ``exit_code`` (int).

Example of a controller's channel::

    {"v": 1, "node": "controller", "event": "ready", "law": "adaptive", "bus": "socketcan vcan0", ...}
    {"v": 1, "node": "controller", "event": "done", "summary": {...}}

A node whose status reader went away keeps running (the channel is then silently closed).
"""

from __future__ import annotations

import json
import os
from typing import Any

VERSION = 1
EVENTS = frozenset({"ready", "progress", "done", "error"})
NODES = frozenset({"emulator", "controller"})


class StatusFormatError(ValueError):
    """A status line that is not a version-1 status object; the text quotes the line."""


class StatusFdError(ValueError):
    """``--status-fd`` names no writable descriptor (a usage error); the text names the option."""


class StatusWriter:
    """Writes status events of one node to a file descriptor (``None``: writes nothing).

    :param node: ``"emulator"`` or ``"controller"``.
    :param fd: an open, writable file descriptor; the writer owns it and closes it on :meth:`close`.
    """

    def __init__(self, node: str, fd: int | None) -> None:
        if node not in NODES:
            raise ValueError(f"node: expected one of {sorted(NODES)}, but got {node!r}")
        self.node = node
        self._file = os.fdopen(fd, "w", encoding="utf-8", closefd=True) if fd is not None else None

    def emit(self, event: str, **fields: Any) -> None:
        """Write one event line; a closed reader (broken pipe) closes the channel quietly."""
        if event not in EVENTS:
            raise ValueError(f"event: expected one of {sorted(EVENTS)}, but got {event!r}")
        if self._file is None:
            return
        line = json.dumps({"v": VERSION, "node": self.node, "event": event, **fields}, separators=(",", ":"))
        try:
            self._file.write(line + "\n")
            self._file.flush()
        except (OSError, ValueError):  # BrokenPipeError; ValueError: closed underneath us
            self._drop()

    def close(self) -> None:
        """Close the channel (idempotent)."""
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
            self._file = None

    def _drop(self) -> None:
        file, self._file = self._file, None
        try:
            if file is not None:
                file.close()
        except OSError:
            pass


def check_status_fd(fd: int | None, option: str = "--status-fd") -> None:
    """A descriptor the node can write its status to.

    :raises StatusFdError: naming ``option``; the descriptor is negative, not open or not writable.
    """
    if fd is None:
        return
    if fd < 0:
        raise StatusFdError(f"{option}: expected an open file descriptor >= 0, but got {fd}")
    try:
        flags = _fd_flags(fd)
    except OSError:
        raise StatusFdError(f"{option}: file descriptor {fd} is not open") from None
    if flags is not None and flags & os.O_ACCMODE == os.O_RDONLY:
        raise StatusFdError(f"{option}: file descriptor {fd} is not writable")


def report_error(node: str, fd: int | None, message: str, exit_code: int) -> None:
    """Write one ``error`` event and close the channel; nothing when ``fd`` is unusable."""
    try:
        check_status_fd(fd)
    except StatusFdError:
        return
    writer = StatusWriter(node, fd)
    writer.emit("error", message=message, exit_code=exit_code)
    writer.close()


def _fd_flags(fd: int) -> int | None:
    os.fstat(fd)  # raises OSError when the descriptor is not open
    try:
        import fcntl
    except ImportError:  # not POSIX: open is all we can tell
        return None
    return fcntl.fcntl(fd, fcntl.F_GETFL)


def parse_status_line(line: str) -> dict[str, Any]:
    """One status line -> its object.

    :raises StatusFormatError: not JSON, not an object, another version, an unknown node or event.
    """
    try:
        doc = json.loads(line)
    except json.JSONDecodeError:
        raise StatusFormatError(f"status line is not JSON: {line.strip()[:120]!r}") from None
    if not isinstance(doc, dict):
        raise StatusFormatError(f"status line is not an object: {line.strip()[:120]!r}")
    if doc.get("v") != VERSION:
        raise StatusFormatError(f"status line: expected version {VERSION}, but got {doc.get('v')!r}")
    if doc.get("node") not in NODES or doc.get("event") not in EVENTS:
        raise StatusFormatError(f"status line: unknown node or event: {line.strip()[:120]!r}")
    return doc
