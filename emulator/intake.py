"""SOI command intake: which SOI_CMD frames the engine applies, and why the others are rejected.

Rules, in order (the first that fails names the rejection reason, and every rejection is counted):

1. ``source_address``: the frame must come from the controller's claimed address (J1939 address
   claim; the configured ``controller_address`` until a controller has claimed).
2. ``crc`` / ``counter_repeat`` / ``counter_jump`` / ``hysteresis``: E2E profile 2 check
   (:class:`dbc.E2EReceiver`), before anything is decoded.
3. ``decode``: the payload must decode (length 8).
4. ``cylinder``: 1..6.
5. ``cycle_past``: the cylinder's injection for that cycle has already been latched.
   ``cycle_ahead``: more than ``command_horizon_cycles`` ahead of the next injection.

An accepted command is stored for its cylinder and cycle (a later valid one replaces it). When
the ECU latches a cylinder's injection it takes the stored command, clamps it to the safe window
and rate-limits it against the last applied SOI (both counted as adjustments, not rejections).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import can

from common.ratelimit import limit_step
from dbc import Codec, CodecError, E2EReceiver
from dbc.codec import unwrap_counter

from .ecu import EcuConfig


@dataclass(frozen=True)
class Command:
    cylinder: int
    cycle: int
    soi_cad: float
    mode: int


@dataclass
class SoiIntake:
    """Validates SOI_CMD frames against the engine position (see the module docstring).

    :param next_cycle: callable ``cylinder -> cycle number of its next un-latched injection``.
    """

    codec: Codec
    ecu: EcuConfig
    rejections: Counter[str] = field(default_factory=Counter)
    adjustments: Counter[str] = field(default_factory=Counter)
    accepted: int = 0
    last_accepted: Command | None = None
    #: the address SOI_CMD must come from: the controller's claimed one (``None``: ``ecu.controller_address``)
    controller_address: int | None = None
    _e2e: E2EReceiver = field(default_factory=E2EReceiver)
    _pending: dict[tuple[int, int], Command] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._spec = self.codec.spec("SOI_CMD")
        self._data_id = self._spec.e2e_data_id
        self._cycle_modulo = self.codec.modulo("SOI_CMD", "Cycle")

    def offer(self, msg: can.Message, next_cycle: dict[int, int]) -> str | None:
        """Take one SOI_CMD frame; returns ``None`` if accepted, else the (counted) rejection reason.

        :param next_cycle: for each cylinder, the engine cycle of its next injection not yet latched.
        """
        reason = self._check(msg, next_cycle)
        if reason is not None:
            self.rejections[reason] += 1
        else:
            self.accepted += 1
        return reason

    def _check(self, msg: can.Message, next_cycle: dict[int, int]) -> str | None:
        expected = self.ecu.controller_address if self.controller_address is None else self.controller_address
        if msg.arbitration_id & 0xFF != expected:
            return "source_address"
        payload = bytes(msg.data)
        if len(payload) != self._spec.length:
            return "decode"
        e2e_reason = self._e2e.check(msg.arbitration_id, payload, self._data_id)
        if e2e_reason is not None:
            return e2e_reason
        try:
            signals = self.codec.decode(msg).signals
        except CodecError:
            return "decode"
        cylinder = int(signals["Cylinder"])
        if cylinder not in next_cycle:
            return "cylinder"
        upcoming = next_cycle[cylinder]
        cycle = unwrap_counter(int(signals["Cycle"]), upcoming, self._cycle_modulo)
        if cycle < upcoming:
            return "cycle_past"
        if cycle > upcoming + self.ecu.command_horizon_cycles:
            return "cycle_ahead"
        command = Command(cylinder, cycle, float(signals["SOI"]), int(signals["Mode"]))
        self._pending[(cylinder, cycle)] = command
        self.last_accepted = command
        return None

    def take(self, cylinder: int, cycle: int) -> Command | None:
        """The command stored for this injection (and forget older ones of the cylinder)."""
        command = self._pending.pop((cylinder, cycle), None)
        for key in [k for k in self._pending if k[0] == cylinder and k[1] < cycle]:
            del self._pending[key]
        return command

    def has(self, cylinder: int, cycle: int) -> bool:
        return (cylinder, cycle) in self._pending

    def apply_limits(self, soi_cad: float, last_soi_cad: float | None) -> float:
        """Clamp to the safe window, then rate-limit against the last applied SOI (counted)."""
        value = self.ecu.clamp(soi_cad)
        if value != soi_cad:
            self.adjustments["clamped"] += 1
        value, limited = limit_step(value, last_soi_cad, self.ecu.soi_rate_cad_per_cycle)
        if limited:
            self.adjustments["rate_limited"] += 1
        return value

    @property
    def total_rejected(self) -> int:
        return sum(self.rejections.values())
