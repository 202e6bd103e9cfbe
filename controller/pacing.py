"""When the controller may sleep in ``recv`` (a mixin of :class:`controller.node.ControllerNode`).

Without ``busy_poll`` it sleeps until a frame comes or the J1939 services have something due. With
``busy_poll`` it polls without sleeping from :data:`POLL_AHEAD_S` before the next COMBUSTION frame is
due (the last one's arrival plus the gap between the last two) until the frame comes, or half a
slot after it was due: the frame meets a running node instead of one the kernel must wake (40-180 us
on a VM, the largest part of the loop latency), and the node still sleeps most of each slot (a few per
cent of a CPU), so realtime scheduling is never throttled.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

POLL_AHEAD_S = 0.001  #: ``busy_poll``: polling starts this long before the next COMBUSTION frame is due, s


class Pacing:
    """How long the next ``recv`` may wait (see the module docstring)."""

    busy_poll: bool
    j1939: Any
    clock: Callable[[], float]
    j1939_clock: Callable[[], float]
    _j1939_due: float
    _latest: dict[str, Any]
    _last_combustion_rx: float | None
    _combustion_gap_s: float | None  #: clock s between the last two COMBUSTION frames (under 1 s)

    def _wait_s(self) -> float:
        """How long the next ``recv`` may wait: until the J1939 services have something due (at most
        0.1 s); with ``busy_poll``, 0 inside the window before the next COMBUSTION frame."""
        due = self._j1939_due if self.j1939 is not None else math.inf
        wait = min(0.1, max(0.0, due - self.j1939_clock()))
        expected = self._next_combustion_s() if self.busy_poll else None
        if expected is not None:
            ahead, slot_s = expected[0] - POLL_AHEAD_S - self.clock(), expected[1]
            if ahead > 0:
                wait = min(wait, ahead)
            elif ahead > -POLL_AHEAD_S - 0.5 * slot_s:
                wait = 0.0
        return wait

    def _next_combustion_s(self) -> tuple[float, float] | None:
        """(clock s when the next COMBUSTION frame is due, the gap s between the last two), or ``None``
        before two came. The gap is measured, not computed from a speed: it holds at any time scale of
        the engine and whatever its speed signal says."""
        last, gap_s = self._last_combustion_rx, self._combustion_gap_s
        if last is None or gap_s is None:
            return None
        return last + gap_s, gap_s
