"""The progress line: quiet off a terminal; done, failed and ETA on one."""

from __future__ import annotations

import io

from common.progress import Progress, format_eta


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_writes_nothing_when_the_stream_is_not_a_terminal():
    stream = io.StringIO()
    bar = Progress(10, "campaign", stream=stream)
    bar.update(5, 1)
    bar.close()
    assert stream.getvalue() == ""


def test_progress_on_a_terminal_shows_done_failed_and_eta():
    stream = _Tty()
    bar = Progress(10, "campaign", stream=stream, min_interval_s=0.0)
    bar.update(0)
    bar.update(4, 1)
    bar.close()
    last = stream.getvalue().rstrip("\n").split("\r")[-1]
    assert last.startswith("campaign: 4/10 done, 1 failed") and "ETA" in last


def test_eta_reads_in_hours_minutes_and_seconds():
    assert (format_eta(12.2), format_eta(185), format_eta(3725), format_eta(float("nan"))) == (
        "12s",
        "3m05s",
        "1h02m",
        "-",
    )
