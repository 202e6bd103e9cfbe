"""The engine node's J1939 glue (a mixin of :class:`emulator.node.EngineNode`): the services'
clock, the key-on claim, sending what the services have due, engine hours."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from j1939 import Diagnostics, DtcTable, J1939Services, load_dtc_table
from j1939.config import J1939Config

from .diagnosis import EngineDiagnosis
from .frames import CYCLIC_MESSAGES

#: The engine's event-driven messages (answered on request like the cyclic ones).
EVENT_MESSAGES = ("COMBUSTION", "COMBUSTION_DETAIL", "SIM_TRUTH")

if TYPE_CHECKING:
    from dbc import Codec


class EngineServices:
    """J1939 services of the engine node (see the module docstring)."""

    codec: Codec
    t: float
    _theta: float
    mode: Any
    clock: Any
    faults: Any
    _cylinders: tuple[int, ...]

    def _init_j1939(self, config: J1939Config | None, dtc_table: DtcTable | None) -> None:
        """The services of ``config`` (``None``: the node runs without J1939 services)."""
        codec = self.codec
        self.j1939: J1939Services | None = None
        self._own = {n for n, s in codec.specs.items() if s.sender == "ENGINE"}
        self._j1939_base = self._wall_key = 0.0
        self._j1939_due = -math.inf  #: when the services next have something to send (J1939 time)
        if config is None:
            return
        diagnostics = Diagnostics(codec)
        sends = [n for n in (*CYCLIC_MESSAGES, *EVENT_MESSAGES) if n in self._own]
        self.j1939 = J1939Services(codec, config, codec.node_addresses["ENGINE"], transmits=sends,
                                   diagnostics=diagnostics, engine_hours=self._engine_hours)  # fmt: skip
        self.diagnosis = EngineDiagnosis(codec, dtc_table or load_dtc_table(), diagnostics, self.faults,
                                         self._cylinders)  # fmt: skip

    # -- J1939 -----------------------------------------------------------------------------------
    def j1939_now(self) -> float:
        """The J1939 services' clock, s from key-on: simulated time in lockstep, wall time in realtime."""
        if self.mode.name == "LOCKSTEP":
            return self.t - self._j1939_base
        return self.clock() - self._wall_key

    def _key_on(self) -> None:
        """Claim the address before the plant starts and wait ``settle_s`` for a contending claim
        (J1939-81): simulated time in lockstep (the bus is read once, at its end), wall time in realtime."""
        assert self.j1939 is not None
        self._wall_key = self.clock()
        self._services()
        self._flush()
        if self.mode.name == "LOCKSTEP":
            self._drain()
            self._j1939_base = -self.j1939.config.settle_s  # the plant's t = 0 is the end of the wait
        else:
            self._receive_until(self._wall_key + self.j1939.config.settle_s)
        self._services()
        if self.mode.name != "LOCKSTEP":
            self._flush()  # realtime: what the wait brought an answer to goes out now, not at t = 0

    def _services(self) -> None:
        """Send what the J1939 services have due (the diagnosis sampled first)."""
        assert self.j1939 is not None
        now = self.j1939_now()
        if now < self._j1939_due:
            return
        due = self.j1939.next_due()
        if due is None or now < due:
            self._j1939_due = math.inf if due is None else due
            return
        base = {c for c in self._cylinders if self._on_base_map(c)}
        self.diagnosis.update(now, self.t, self._misses_in_row, base, self.intake.rejections)
        for msg in self.j1939.poll(now):
            msg.timestamp, msg.is_rx = self.t, False  # logs carry simulated time
            self._transmit(self.codec.name_of(msg.arbitration_id) or "J1939", msg, None)
        self._j1939_due = -math.inf  # asked again at the next step

    def _engine_hours(self) -> tuple[float, float]:
        """Engine hours and revolutions of this run (SPN 247, 249)."""
        return self.t / 3600.0, self._theta / 360.0

