"""The shared per-cycle rate limiter."""

from __future__ import annotations

import pytest

from common.ratelimit import limit_step


def test_a_step_within_the_limit_is_taken_whole() -> None:
    assert limit_step(-4.0, -6.0, 2.0) == (-4.0, False)


@pytest.mark.parametrize(("target", "expected"), [(10.0, -4.0), (-20.0, -8.0)])
def test_a_larger_step_is_cut_to_the_limit_in_its_direction(target: float, expected: float) -> None:
    assert limit_step(target, -6.0, 2.0) == (expected, True)


def test_the_first_value_has_nothing_to_be_limited_against() -> None:
    assert limit_step(3.0, None, 0.5) == (3.0, False)
