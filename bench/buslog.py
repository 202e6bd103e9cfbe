"""The bench's one bus-log decoder: frames from any python-can log (or memory) through the shared codec.

:func:`read_log` reads a log file of any format :class:`can.LogReader` knows (.blf .asc .log .csv
.trc, .mf4 with the extra ``mf4``), timestamps as recorded: the project's logs are anchored at the
wall clock (:mod:`transport.logfile`), so the bench works on relative time, seconds since the first
frame (:func:`relative_time`; ``FrameCounts.first_timestamp``). :func:`decode_frames` turns a stream
of frames into :class:`dbc.Decoded` frames (message name, scaled signals, timestamp in s as logged),
in stream order:

- error and remote frames are skipped and counted ``non_data``;
- a frame whose identifier is not in the DBC (or is a standard 11-bit frame) is counted ``unknown``;
- with ``names``, frames of other messages are skipped (counted in ``total`` only, not decoded);
- with ``e2e`` (default), E2E-protected messages (COMBUSTION, SOI_CMD, BENCH_CMD) are checked by one
  :class:`dbc.E2EReceiver` for the whole stream; a rejected frame is dropped and counted by reason
  (``crc``, ``counter_repeat``, ``counter_jump``, ``hysteresis``);
- a frame the codec cannot decode is counted ``decode_errors``;
- every frame yielded is counted in ``per_message``.

:class:`CycleUnwrapper` puts a wrapping counter (the 16-bit engine ``Cycle``) back on the unbounded
count per key, with :func:`dbc.codec.unwrap_counter` (the nodes' own unwrapping).
"""

from __future__ import annotations

import struct
from collections import Counter
from collections.abc import Collection, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from dbc import Codec, Decoded, DecodeError, E2EReceiver, UnknownMessageError
from dbc.codec import unwrap_counter

__all__ = ["CycleUnwrapper", "FrameCounts", "LogFileError", "decode_frames", "read_log", "relative_time"]


class LogFileError(ValueError):
    """A log file that python-can cannot read (unknown format, truncated or corrupt), one line naming it."""


@dataclass
class FrameCounts:
    """Frames read from a stream: accepted per message name, and the skipped/rejected ones.

    ``first_timestamp`` is the timestamp (s) of the stream's first frame of any kind (``None`` before
    one was read); it is not part of :meth:`as_dict`.
    """

    total: int = 0
    per_message: Counter[str] = field(default_factory=Counter)
    unknown: int = 0
    decode_errors: int = 0
    non_data: int = 0
    e2e_rejected: Counter[str] = field(default_factory=Counter)
    first_timestamp: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (sorted keys in the sub-dictionaries)."""
        return {
            "total": self.total,
            "per_message": dict(sorted(self.per_message.items())),
            "unknown": self.unknown,
            "decode_errors": self.decode_errors,
            "non_data": self.non_data,
            "e2e_rejected": dict(sorted(self.e2e_rejected.items())),
        }


def read_log(path: str | Path) -> Iterator[can.Message]:
    """The frames of a python-can log file, in file order (timestamps in s as recorded).

    :raises LogFileError: (while iterating) the format is unknown or the file is truncated or corrupt.
    """
    try:
        with can.LogReader(str(path)) as reader:
            yield from reader
    except (ValueError, struct.error, EOFError, can.io.blf.BLFParseError) as exc:
        raise LogFileError(f"{path}: cannot read the log: {exc}") from exc


def relative_time(messages: Iterable[can.Message]) -> Iterator[can.Message]:
    """The frames with their timestamps made relative to the first frame's (s; the first is 0).

    The frames are changed in place (a reader's frames are its own); for simulated-time logs this is
    the simulated time, for a wall-clock recording the time since recording began.
    """
    start: float | None = None
    for msg in messages:
        if start is None:
            start = float(msg.timestamp)
        msg.timestamp = float(msg.timestamp) - start
        yield msg


def decode_frames(
    messages: Iterable[can.Message],
    codec: Codec | None = None,
    *,
    names: Collection[str] | None = None,
    e2e: bool = True,
    counts: FrameCounts | None = None,
) -> Iterator[Decoded]:
    """Decode a frame stream with the shared codec (rules in the module docstring).

    Parameters
    ----------
    messages : iterable of can.Message
        Frames in log order, e.g. :func:`read_log` or frames recorded in memory.
    codec : Codec, optional
        Decoder (default :meth:`Codec.default`, the shipped DBC).
    names : collection of str, optional
        Decode only these messages (default: all of the DBC).
    e2e : bool
        Check E2E-protected messages and drop rejected frames.
    counts : FrameCounts, optional
        Updated while the stream is consumed.

    Yields
    ------
    dbc.Decoded
        Accepted frames; ``timestamp`` is the frame's own (s).
    """
    codec = codec or Codec.default()
    counts = counts if counts is not None else FrameCounts()
    receiver = E2EReceiver() if e2e else None
    for msg in messages:
        counts.total += 1
        if counts.first_timestamp is None:
            counts.first_timestamp = float(msg.timestamp)
        if msg.is_error_frame or msg.is_remote_frame:
            counts.non_data += 1
            continue
        name = codec.name_of(msg.arbitration_id) if msg.is_extended_id else None
        if name is None:
            counts.unknown += 1
            continue
        if names is not None and name not in names:
            continue
        data_id = codec.spec(name).e2e_data_id if receiver is not None else None
        if receiver is not None and data_id is not None:
            reason = receiver.check(msg.arbitration_id, bytes(msg.data), data_id)
            if reason is not None:
                counts.e2e_rejected[reason] += 1
                continue
        try:
            decoded = codec.decode(msg)
        except UnknownMessageError:
            counts.unknown += 1
            continue
        except DecodeError:
            counts.decode_errors += 1
            continue
        counts.per_message[name] += 1
        yield decoded


class CycleUnwrapper:
    """Unwraps a wrapping counter (modulo ``modulo``, e.g. the 16-bit Cycle) separately per key.

    The first value of a key is taken as is; every later one is the value congruent to it modulo
    ``modulo`` nearest to the key's previous unwrapped value (:func:`dbc.codec.unwrap_counter`), so a
    late frame from before a wrap goes back below it. Results are never negative: a counter that
    seems to step back below its first value stays on the first lap.
    """

    def __init__(self, modulo: int) -> None:
        self._modulo = modulo
        self._last: dict[int, int] = {}

    def __call__(self, key: int, raw: int) -> int:
        """The unwrapped value of ``raw`` (0..modulo-1) for ``key``."""
        last = self._last.get(key)
        value = raw if last is None else unwrap_counter(raw, last, self._modulo)
        if value < 0:
            value += self._modulo
        self._last[key] = value
        return value
