"""A progress line for long work (``hil paper``, ``hil sweep``, campaigns): done/total, elapsed, ETA.

On a terminal the line is rewritten in place (``\\r``) and ended with a newline when the work is done
or :meth:`Progress.close` is called; when the stream is not a terminal (a CI log, a pipe) nothing is
written at all, so logs keep only the commands' own lines.

The ETA is the mean time per finished item since the first :meth:`Progress.update` times the items
left; before any item finished it is ``?``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "format_eta"]


def format_eta(seconds: float | None) -> str:
    """``?``, ``42 s``, ``3 min 05 s`` or ``1 h 02 min`` (rounded to whole seconds)."""
    if seconds is None:
        return "?"
    s = max(0, round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """One progress line on ``stream`` (default stderr), only when it is a terminal.

    :param label: what is being done, e.g. ``"hil paper"``.
    :param total: number of items (> 0).
    :param unit: the items' name in the line (``"runs"``, ``"points"``).
    :param clock: seconds, monotonic (injected for tests).
    """

    def __init__(
        self,
        label: str,
        total: int,
        *,
        unit: str = "",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.label = label
        self.total = max(1, int(total))
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._clock = clock
        self._t0 = clock()
        self._first_done: int | None = None
        self._t_first = self._t0
        self._open = False
        self.done = 0

    def eta_s(self) -> float | None:
        """Seconds left at the mean rate since the first update (``None`` before an item finished)."""
        if self._first_done is None or self.done <= self._first_done:
            return None
        rate_s = (self._clock() - self._t_first) / (self.done - self._first_done)
        return rate_s * (self.total - self.done)

    def line(self, note: str = "") -> str:
        """The text of the line: ``label: done / total unit, elapsed, ETA eta[: note]``."""
        unit = f" {self.unit}" if self.unit else ""
        elapsed, eta = format_eta(self._clock() - self._t0), format_eta(self.eta_s())
        text = f"{self.label}: {self.done} / {self.total}{unit}, {elapsed} elapsed, ETA {eta}"
        return f"{text}: {note}" if note else text

    def update(self, done: int, note: str = "") -> None:
        """``done`` items finished (absolute count); ``note`` says what runs now."""
        self.done = min(int(done), self.total)
        if self._first_done is None:  # work done before this process (e.g. a resumed sweep) has no rate
            self._first_done, self._t_first = self.done, self._clock()
        if not self.enabled:
            return
        self.stream.write("\r\x1b[K" + self.line(note))
        self._open = True
        if self.done >= self.total:
            self.close()
        self.stream.flush()

    def advance(self, n: int = 1, note: str = "") -> None:
        """``n`` more items finished."""
        self.update(self.done + n, note)

    def close(self) -> None:
        """End the line on a terminal (idempotent)."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
