"""Diagnostic trouble codes of one node (SAE J1939-73): active (DM1), previously active (DM2), clear
(DM3 previously active, DM11 active) and the DM1/DM2 payload.

The node reports conditions, this class keeps the codes: :meth:`Diagnostics.set` for a level (active
while it lasts), :meth:`Diagnostics.event` for an event (active for the entry's ``hold_s`` after
the last one). A DTC that goes from inactive to active counts one occurrence (7 bits, at most 126);
one that goes inactive becomes previously active. Payload layout: the DBC's DM1 (lamps in bytes
0-1, the first DTC in bytes 2-5; every further DTC repeats bytes 2-5's layout).
"""

from __future__ import annotations

from dataclasses import dataclass

import can

from dbc import Codec

from .dtc import DtcEntry, Lamp

MAX_OCCURRENCES = 126  #: 127 is "not available"
_LAMP_SIGNAL = {
    Lamp.MIL: "MalfunctionIndicatorLampStatus",
    Lamp.RED: "RedStopLampStatus",
    Lamp.AMBER: "AmberWarningLampStatus",
    Lamp.PROTECT: "ProtectLampStatus",
}
_FLASH = ("FlashProtectLamp", "FlashAmberWarningLamp", "FlashRedStopLamp", "FlashMalfunctionIndicatorLamp")


@dataclass(frozen=True)
class ActiveDtc:
    """One DTC as DM1/DM2 carry it."""

    spn: int
    fmi: int
    occurrences: int
    lamp: Lamp


@dataclass
class _Code:
    lamp: Lamp
    hold_s: float
    occurrences: int = 0
    active: bool = False
    previously_active: bool = False
    until: float = float("-inf")  #: an event's DTC stays active until then


class Diagnostics:
    """The DTCs of one node (see the module docstring)."""

    def __init__(self, codec: Codec) -> None:
        self.codec = codec
        self._codes: dict[tuple[int, int], _Code] = {}
        self._order: list[tuple[int, int]] = []  #: first-activation order (stable DM1 content)

    def set(self, entry: DtcEntry, active: bool, now: float, *, cylinder: int | None = None,
            spn: int | None = None) -> None:  # fmt: skip
        """A level condition: the DTC of ``entry`` (its cylinder's, or the sensor ``spn``) is active
        exactly while ``active`` is true."""
        code = self._code(entry, cylinder, spn)
        self._transition(code, active or now < code.until)

    def event(self, entry: DtcEntry, now: float, *, cylinder: int | None = None,
              spn: int | None = None) -> None:  # fmt: skip
        """An event condition: the DTC is active from now for the entry's ``hold_s``."""
        code = self._code(entry, cylinder, spn)
        code.until = now + entry.hold_s
        self._transition(code, True)

    def expire(self, now: float) -> None:
        """End the event DTCs whose hold time is over."""
        for code in self._codes.values():
            if code.active and code.hold_s > 0 and now >= code.until:
                self._transition(code, False)

    def active(self) -> list[ActiveDtc]:
        return [self._dtc(k) for k in self._order if self._codes[k].active]

    def previously_active(self) -> list[ActiveDtc]:
        return [self._dtc(k) for k in self._order if self._codes[k].previously_active]

    def clear_active(self) -> None:
        """DM11: the active DTCs are cleared (a condition that persists sets its DTC again)."""
        for code in self._codes.values():
            if code.active:
                code.active, code.previously_active, code.until = False, True, float("-inf")

    def clear_previously_active(self) -> None:
        """DM3: forget the previously active DTCs and their occurrence counts."""
        for code in self._codes.values():
            if code.previously_active and not code.active:
                code.previously_active, code.occurrences = False, 0

    def payload(self, dtcs: list[ActiveDtc]) -> bytes:
        """The DM1/DM2 data: lamps (on when any of ``dtcs`` lights them), then 4 bytes per DTC;
        without DTCs the 8-byte "no DTC" frame (SPN 0, FMI 0, bytes 6-7 0xFF)."""
        lamps: dict[str, int] = {signal: 0 for signal in _LAMP_SIGNAL.values()}
        for dtc in dtcs:
            lamps[_LAMP_SIGNAL[dtc.lamp]] = 1
        lamps.update({signal: 3 for signal in _FLASH})  # no flashing: "not available" (bits 1)
        if not dtcs:
            return self._frame(lamps, 0, 0, 0)
        frames = [self._frame(lamps, d.spn, d.fmi, d.occurrences) for d in dtcs]
        return frames[0][:2] + b"".join(f[2:6] for f in frames)

    def decode(self, payload: bytes) -> tuple[dict[str, int], list[tuple[int, int, int]]]:
        """A DM1/DM2 payload -> (lamp signals, [(SPN, FMI, occurrences), ...]); the inverse of
        :meth:`payload` (used by tests and tools; the DBC's layout again)."""
        first = self._decode(payload[:6].ljust(8, b"\xff"))
        lamps = {s: int(first[s]) for s in _LAMP_SIGNAL.values()}
        dtcs = []
        for offset in range(2, len(payload) - 3, 4):
            s = self._decode(payload[:2] + payload[offset : offset + 4] + b"\xff\xff")
            spn = int(s["SPN"]) | (int(s["SPNHigh"]) << 16)
            if spn or int(s["FMI"]):
                dtcs.append((spn, int(s["FMI"]), int(s["OccurrenceCount"])))
        return lamps, dtcs

    # -- internals -----------------------------------------------------------------------------
    def _code(self, entry: DtcEntry, cylinder: int | None, spn: int | None) -> _Code:
        key = (entry.spn_for(cylinder, spn), entry.fmi)
        code = self._codes.get(key)
        if code is None:
            code = self._codes[key] = _Code(entry.lamp, entry.hold_s)
            self._order.append(key)
        return code

    def _transition(self, code: _Code, active: bool) -> None:
        if active and not code.active:
            code.occurrences = min(code.occurrences + 1, MAX_OCCURRENCES)
        elif code.active and not active:
            code.previously_active = True
        code.active = active

    def _dtc(self, key: tuple[int, int]) -> ActiveDtc:
        code = self._codes[key]
        return ActiveDtc(key[0], key[1], code.occurrences, code.lamp)

    def _frame(self, lamps: dict[str, int], spn: int, fmi: int, occurrences: int) -> bytes:
        values = {**lamps, "SPN": spn & 0xFFFF, "SPNHigh": spn >> 16, "FMI": fmi,
                  "OccurrenceCount": occurrences, "SPNConversionMethod": 0}  # fmt: skip
        return bytes(self.codec.encode("DM1", values).data)

    def _decode(self, data: bytes) -> dict[str, float]:
        frame = can.Message(arbitration_id=self.codec.spec("DM1").frame_id, data=data)
        return self.codec.decode(frame).signals
