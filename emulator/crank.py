"""Crank-angle bookkeeping: firing slots, their engine cycles, and event angles.

Pure arithmetic (no clock): the node turns angles into simulated times with the imposed speed.
The firing order and the exhaust valve opening come from the engine file (``geometry``); with
``n`` cylinders TDCs are ``720 / n`` CAD apart. Slot ``j`` (0-based) fires cylinder
``firing_order[j % n]`` in engine cycle ``j // n + 1`` at TDC angle ``FIRST_TDC_CAD + (720 / n) j``
(crank degrees since start).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, NamedTuple

CYCLE_CAD = 720.0
FIRST_TDC_CAD = 30.0


class Kind(IntEnum):
    LATCH = 0  #: the ECU latches the cylinder's SOI (command deadline)
    TDC = 1  #: combustion is computed
    REPORT = 2  #: the COMBUSTION frame goes out (at EVO)


class CrankEvent(NamedTuple):
    angle_cad: float
    kind: Kind
    slot: int
    cylinder: int
    cycle: int


@dataclass(frozen=True)
class CrankLayout:
    """Where the cylinders fire: ``firing_order`` (cylinder numbers) and ``evo_cad`` (exhaust valve
    opening, CAD aTDC: the combustion analyser reports the event then)."""

    firing_order: tuple[int, ...]
    evo_cad: float

    @classmethod
    def from_geometry(cls, geometry: Any) -> CrankLayout:
        """From the engine file's ``geometry`` section (:class:`emulator.plant.config.Geometry`)."""
        return cls(tuple(geometry.firing_order), float(geometry.evo_cad))

    @property
    def n_cyl(self) -> int:
        return len(self.firing_order)

    @property
    def slot_cad(self) -> float:
        """Crank angle between consecutive TDCs, CAD."""
        return CYCLE_CAD / self.n_cyl

    def cylinder(self, slot: int) -> int:
        return self.firing_order[slot % self.n_cyl]

    def cycle(self, slot: int) -> int:
        return slot // self.n_cyl + 1

    def tdc_angle(self, slot: int) -> float:
        """Crank angle of the slot's TDC, CAD since start."""
        return FIRST_TDC_CAD + self.slot_cad * slot

    def events_for_slot(self, slot: int, latch_advance_cad: float) -> tuple[CrankEvent, ...]:
        """The slot's latch (``latch_advance_cad`` before TDC), TDC and report (at EVO) events."""
        tdc, cylinder, cycle = self.tdc_angle(slot), self.cylinder(slot), self.cycle(slot)
        return (
            CrankEvent(tdc - latch_advance_cad, Kind.LATCH, slot, cylinder, cycle),
            CrankEvent(tdc, Kind.TDC, slot, cylinder, cycle),
            CrankEvent(tdc + self.evo_cad, Kind.REPORT, slot, cylinder, cycle),
        )


class CrankSchedule:
    """Yields crank events in angle order, generating slots lazily."""

    def __init__(self, latch_advance_cad: float, layout: CrankLayout) -> None:
        if not 0.0 < latch_advance_cad < layout.slot_cad:
            raise ValueError(
                f"latch_advance_cad: expected 0..{layout.slot_cad:g} CAD, but got {latch_advance_cad}"
            )
        self.layout = layout
        self._advance = latch_advance_cad
        self._queue: list[CrankEvent] = []
        self._next_slot = 0
        self._fill()

    def _fill(self) -> None:
        # slots far enough ahead that no later slot can have an earlier event
        layout = self.layout
        horizon = (self._queue[0].angle_cad if self._queue else 0.0) + layout.evo_cad + layout.slot_cad
        while layout.tdc_angle(self._next_slot) - self._advance <= horizon:
            for event in layout.events_for_slot(self._next_slot, self._advance):
                heapq.heappush(self._queue, event)
            self._next_slot += 1

    def peek(self) -> CrankEvent:
        return self._queue[0]

    def pop(self) -> CrankEvent:
        event = heapq.heappop(self._queue)
        self._fill()
        return event
