"""Crank-angle bookkeeping: firing slots, their engine cycles, and event angles.

Pure arithmetic (no clock): the node turns angles into simulated times with the imposed speed.
Firing order 1-5-3-6-2-4, 120 CAD apart. Slot ``j`` (0-based) fires cylinder ``FIRING[j % 6]`` in
engine cycle ``j // 6 + 1`` at TDC angle ``FIRST_TDC_CAD + 120 j`` (crank degrees since start).
"""

from __future__ import annotations

import heapq
from enum import IntEnum
from typing import NamedTuple

FIRING_ORDER = (1, 5, 3, 6, 2, 4)
SLOT_CAD = 120.0
CYCLE_CAD = 720.0
FIRST_TDC_CAD = 30.0
EVO_CAD = 137.0  #: exhaust valve opening, CAD aTDC: the analyser reports the event then


class Kind(IntEnum):
    LATCH = 0  #: the ECU latches the cylinder's SOI (command deadline)
    TDC = 1  #: combustion is computed
    REPORT = 2  #: the COMBUSTION frame goes out (at EVO)


class CrankEvent(NamedTuple):
    angle_cad: float
    kind: Kind
    slot: int

    @property
    def cylinder(self) -> int:
        return FIRING_ORDER[self.slot % 6]

    @property
    def cycle(self) -> int:
        return self.slot // 6 + 1


def tdc_angle(slot: int) -> float:
    return FIRST_TDC_CAD + SLOT_CAD * slot


def events_for_slot(slot: int, latch_advance_cad: float) -> tuple[CrankEvent, ...]:
    tdc = tdc_angle(slot)
    return (
        CrankEvent(tdc - latch_advance_cad, Kind.LATCH, slot),
        CrankEvent(tdc, Kind.TDC, slot),
        CrankEvent(tdc + EVO_CAD, Kind.REPORT, slot),
    )


class CrankSchedule:
    """Yields crank events in angle order, generating slots lazily."""

    def __init__(self, latch_advance_cad: float) -> None:
        if not 0.0 < latch_advance_cad < SLOT_CAD:
            raise ValueError(f"latch_advance_cad: expected 0..{SLOT_CAD:g} CAD, but got {latch_advance_cad}")
        self._advance = latch_advance_cad
        self._queue: list[CrankEvent] = []
        self._next_slot = 0
        self._fill()

    def _fill(self) -> None:
        # slots far enough ahead that no later slot can have an earlier event
        horizon = (self._queue[0].angle_cad if self._queue else 0.0) + EVO_CAD + SLOT_CAD
        while tdc_angle(self._next_slot) - self._advance <= horizon:
            for event in events_for_slot(self._next_slot, self._advance):
                heapq.heappush(self._queue, event)
            self._next_slot += 1

    def peek(self) -> CrankEvent:
        return self._queue[0]

    def pop(self) -> CrankEvent:
        event = heapq.heappop(self._queue)
        self._fill()
        return event
