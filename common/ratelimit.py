"""The one per-cycle rate limiter both nodes use on SOI (the engine's intake, the controller's limiter)."""

from __future__ import annotations

import math


def limit_step(target: float, previous: float | None, max_step: float) -> tuple[float, bool]:
    """Move from ``previous`` toward ``target`` by at most ``max_step`` (same unit, e.g. CAD per cycle).

    Returns ``(value, limited)``: ``target`` itself when the step is within ``max_step`` or there is no
    ``previous`` (the first value), else ``previous +- max_step`` with ``limited`` true.
    """
    if previous is None:
        return target, False
    delta = target - previous
    if abs(delta) <= max_step:
        return target, False
    return previous + math.copysign(max_step, delta), True
