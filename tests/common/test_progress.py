"""common.progress: done/total and ETA on a terminal, rewritten in place; nothing when not a terminal."""

from __future__ import annotations

import io

import pytest

from common.progress import Progress, format_eta


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


class Clock:
    def __init__(self) -> None:
        self.t_s = 100.0

    def __call__(self) -> float:
        return self.t_s


def test_on_a_terminal_the_line_shows_done_total_elapsed_and_eta_and_is_rewritten() -> None:
    out, clock = Terminal(), Clock()
    bar = Progress("hil paper", 4, unit="runs", stream=out, clock=clock)
    bar.update(0, "case1 adaptive")
    clock.t_s += 30.0
    bar.update(1, "case1 feedforward")
    assert out.getvalue() == (
        "\r\x1b[Khil paper: 0 / 4 runs, 0 s elapsed, ETA ?: case1 adaptive"
        "\r\x1b[Khil paper: 1 / 4 runs, 30 s elapsed, ETA 1 min 30 s: case1 feedforward"
    )


def test_the_line_ends_with_a_newline_when_the_work_is_done() -> None:
    out = Terminal()
    bar = Progress("sweep", 2, unit="points", stream=out, clock=Clock())
    bar.update(0)
    bar.update(2)
    assert out.getvalue().endswith("sweep: 2 / 2 points, 0 s elapsed, ETA 0 s\n")
    bar.close()
    assert out.getvalue().count("\n") == 1


def test_not_a_terminal_gets_nothing() -> None:
    out = io.StringIO()
    with Progress("sweep", 3, stream=out) as bar:
        for done in range(4):
            bar.update(done)
    assert out.getvalue() == ""


def test_work_done_before_the_first_update_does_not_count_in_the_rate() -> None:
    clock = Clock()
    bar = Progress("sweep", 10, stream=Terminal(), clock=clock)
    bar.update(6)  # a resumed sweep: 6 points from an earlier run
    clock.t_s += 8.0
    bar.update(8)
    assert bar.eta_s() == pytest.approx(8.0)  # 4 s per point since this run began, 2 points left


@pytest.mark.parametrize(
    ("seconds", "text"), [(None, "?"), (4.4, "4 s"), (185, "3 min 05 s"), (3725, "1 h 02 min")]
)
def test_eta_is_written_in_seconds_minutes_or_hours(seconds: float | None, text: str) -> None:
    assert format_eta(seconds) == text
