"""A progress line for long work: done, failed, rate and ETA, rewritten in place on a terminal.

``Progress(total, label)``; ``.update(done, failed)`` after each finished item; ``.close()`` at the end.
Quiet when the stream (stderr by default) is not a terminal, so logs and pipes stay clean.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress", "format_eta"]


def format_eta(seconds: float) -> str:
    """``"1h02m"``, ``"3m05s"``, ``"12s"``; ``"-"`` while unknown."""
    if seconds != seconds or seconds == float("inf") or seconds < 0:
        return "-"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class Progress:
    """One line ``label: done/total (failed F) R/s ETA T`` on ``stream`` (a terminal only).

    :param total: number of items.
    :param label: what the items are (``"campaign"``, ``"sweep"``).
    :param stream: where to write (default ``sys.stderr``); nothing is written unless it is a tty.
    :param min_interval_s: wall seconds between redraws (the last update is always drawn).
    """

    def __init__(
        self, total: int, label: str, *, stream: TextIO | None = None, min_interval_s: float = 0.2
    ) -> None:
        self.total = int(total)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.min_interval_s = min_interval_s
        self.done = 0
        self.failed = 0
        self._start = time.monotonic()
        self._first_done: int | None = None
        self._last_draw = -1e9

    def line(self) -> str:
        """The text of the line now (also for a caller that prints it elsewhere)."""
        elapsed = time.monotonic() - self._start
        fresh = self.done - (self._first_done or 0)
        rate = fresh / elapsed if elapsed > 0 and fresh > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        failed = f", {self.failed} failed" if self.failed else ""
        return f"{self.label}: {self.done}/{self.total} done{failed}, {rate:.2f}/s, ETA {format_eta(eta)}"

    def update(self, done: int, failed: int = 0) -> None:
        """Record ``done`` items finished so far (failures included) and ``failed`` of them failed."""
        if self._first_done is None:
            self._first_done = done  # items already done before this session (resume) are not timed
            self._start = time.monotonic()
        self.done, self.failed = int(done), int(failed)
        now = time.monotonic()
        if self.enabled and (now - self._last_draw >= self.min_interval_s or self.done >= self.total):
            self.stream.write("\r" + self.line() + "\033[K")
            self.stream.flush()
            self._last_draw = now

    def close(self) -> None:
        """End the line (a newline on a terminal)."""
        if self.enabled:
            self.stream.write("\r" + self.line() + "\033[K\n")
            self.stream.flush()
