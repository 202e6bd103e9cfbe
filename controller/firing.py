"""Checks the configured firing order against the order the COMBUSTION frames arrive in.

The controller cannot read the engine file, so its ``firing_order`` setting may be wrong. With the
right order, the firing slot computed for each valid COMBUSTION frame (``n (cycle - 1) + position of
the cylinder in the order``) is later than the previous frame's, however many frames were lost in
between: losses only make the step larger. With any other order, at least one frame of every engine
cycle appears to fire *before* its predecessor (a descent). The order is declared wrong after
:data:`EVIDENCE_DESCENTS` descents with fewer than :data:`CLEAR_AFTER_FRAMES` in-order frames between
them (so a rare reordered frame never adds up to an alarm), i.e. after about three engine cycles; the
verdict is latched.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

EVIDENCE_DESCENTS = 3  #: descents needed to declare the order wrong
CLEAR_AFTER_FRAMES = 18  #: in-order frames in a row (three cycles of six) that clear the evidence


def mismatch_text(configured: Sequence[int], observed: Sequence[int] | None) -> str:
    """The words for a wrong ``firing_order`` (``observed``: :meth:`FiringOrderCheck.observed_order`,
    ``None`` when it could not be told)."""
    seen = "-".join(map(str, observed)) if observed else "another order"
    wanted = "-".join(map(str, configured))
    return f"COMBUSTION frames arrive in the order {seen}, but the configured firing_order is {wanted}"


class FiringOrderCheck:
    """Watches (cylinder, cycle) of the valid COMBUSTION frames in arrival order.

    :param firing_order: the configured order (cylinder numbers).
    """

    def __init__(self, firing_order: tuple[int, ...]) -> None:
        self.firing_order = tuple(firing_order)
        self._position = {c: i for i, c in enumerate(self.firing_order)}
        self._n = len(self.firing_order)
        self._last_slot: int | None = None
        self._in_order = 0
        self._recent: deque[int] = deque(maxlen=self._n)
        self.descents = 0  #: descents counted since the evidence was last cleared
        self.mismatch = False  #: latched once the order is found wrong

    def slot(self, cylinder: int, cycle: int) -> int:
        """Firing slot of ``cylinder`` in engine ``cycle`` under the configured order (0-based)."""
        return self._n * (cycle - 1) + self._position[cylinder]

    def observe(self, cylinder: int, cycle: int) -> bool:
        """Take one valid frame; returns ``True`` exactly when this frame makes the verdict "wrong"."""
        self._recent.append(cylinder)
        slot = self.slot(cylinder, cycle)
        last, self._last_slot = self._last_slot, slot
        if last is None or slot == last or self.mismatch:
            return False
        if slot > last:
            self._in_order += 1
            if self._in_order >= CLEAR_AFTER_FRAMES:
                self.descents = 0
            return False
        self._in_order = 0
        self.descents += 1
        if self.descents >= EVIDENCE_DESCENTS:
            self.mismatch = True
            return True
        return False

    def observed_order(self) -> tuple[int, ...] | None:
        """The cylinders of the last ``n`` frames in arrival order, if they are ``n`` different ones
        (the engine's actual firing order when no frame was lost), written from cylinder 1 on, as
        firing orders are; else ``None``."""
        recent = tuple(self._recent)
        if len(set(recent)) != self._n:
            return None
        first = recent.index(min(recent))
        return recent[first:] + recent[:first]
