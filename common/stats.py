"""Small statistics both nodes report with (no numpy needed on the hot path)."""

from __future__ import annotations

import math
from collections.abc import Sequence


def percentiles_ms(samples_s: Sequence[float]) -> dict[str, float] | None:
    """p50, p99 and max of durations given in seconds, in milliseconds (``None`` when empty).

    Nearest-rank percentiles: p99 of 100 samples is the 99th smallest.
    """
    if not samples_s:
        return None
    ordered = sorted(samples_s)

    def pick(q: float) -> float:
        return ordered[min(len(ordered) - 1, max(0, int(math.ceil(q * len(ordered))) - 1))] * 1e3

    return {"p50": round(pick(0.50), 4), "p99": round(pick(0.99), 4), "max": round(ordered[-1] * 1e3, 4)}
