"""End-to-end protection: AUTOSAR E2E profile 2 layout with one data ID per message.

Layout (checked against the DBC when the codec loads it): byte 0 is the CRC, the low nibble of
byte 1 is the alive counter (0..15, +1 modulo 16 per frame sent on one CAN identifier).

CRC: CRC-8H2F, polynomial 0x2F, initial value 0xFF, final XOR 0xFF, not reflected, computed over
payload bytes 1..n-1 followed by the message's one-byte data ID (DBC attribute ``E2EDataID``).
This is exactly ``cantools.autosar.end_to_end.compute_profile2_crc(payload, data_id)``; the table
implementation here gives the same result about ten times faster (a test pins the equality).

Receiver rules (:class:`E2EReceiver`), in the spirit of opendbc's parser, per *stream*: one J1939
parameter group (PGN, and for PDU1 the destination) from one source address, exactly what the codec
matches a message by, so that the priority bits (or bits above the 29) cannot open a fresh stream
for a replayed frame:

- a wrong CRC rejects the frame (``crc``);
- a counter equal to the last accepted one rejects the frame (``counter_repeat``: stale or replay);
- a counter that jumps forward by more than ``max_delta`` rejects the frame (``counter_jump``) and
  re-synchronises on it;
- every fault raises a per-identifier fault score by one (saturating at ``max_bad + 1``) and every
  good frame lowers it by one; while the score is ``>= max_bad`` even good frames are rejected
  (``hysteresis``), so a stream that misbehaved repeatedly must prove itself again before its
  values are used (one good frame after ``max_bad`` faults, two after more). No partial update: a
  rejected frame is never decoded.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from .j1939 import PG_MASK

#: The identifier bits that name an E2E stream: parameter group (R, DP, PF, PS) and source address.
STREAM_MASK = PG_MASK | 0xFF


def stream_key(can_id: int) -> int:
    """The E2E stream of a CAN identifier: its parameter group and source address, no priority."""
    return can_id & STREAM_MASK


def _crc8h2f_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _crc8h2f_table()


def profile2_crc(payload: bytes | bytearray, data_id: int) -> int:
    """CRC of an E2E-protected payload: CRC-8H2F over ``payload[1:]`` then ``data_id``.

    :param payload: the whole frame payload; byte 0 (the CRC itself) is not covered.
    :param data_id: the message's data ID, 0..255.
    """
    crc = 0xFF
    for byte in payload[1:]:
        crc = _TABLE[crc ^ byte]
    crc = _TABLE[crc ^ (data_id & 0xFF)]
    return crc ^ 0xFF


def counter_of(payload: bytes | bytearray) -> int:
    """The alive counter of a protected payload (low nibble of byte 1)."""
    return payload[1] & 0x0F


def protect(payload: bytearray, data_id: int, counter: int) -> bytearray:
    """Write ``counter`` into byte 1 and the CRC into byte 0 of ``payload`` (in place) and return it."""
    payload[1] = (payload[1] & 0xF0) | (counter & 0x0F)
    payload[0] = profile2_crc(payload, data_id)
    return payload


@dataclass
class _StreamState:
    last_counter: int | None = None
    fault_score: int = 0


@dataclass
class E2EReceiver:
    """Checks CRC and alive counter of protected frames, per stream (:func:`stream_key`: PGN and
    source address), and counts rejections.

    :param max_delta: largest accepted counter step (1 means no frame may be lost; 3 tolerates two
        lost frames in a row, AUTOSAR's ``MaxDeltaCounter``).
    :param max_bad: fault score at which a stream is held invalid (opendbc's ``MAX_BAD_COUNTER``).
    """

    max_delta: int = 3
    max_bad: int = 3
    rejections: Counter[str] = field(default_factory=Counter)
    _streams: dict[int, _StreamState] = field(default_factory=dict)

    def check(self, can_id: int, payload: bytes | bytearray, data_id: int) -> str | None:
        """Return ``None`` when the frame is accepted, else the rejection reason (also counted)."""
        state = self._streams.setdefault(stream_key(can_id), _StreamState())
        reason = self._verdict(state, payload, data_id)
        if reason is None:
            if state.fault_score >= self.max_bad:
                reason = "hysteresis"
            state.fault_score = max(0, state.fault_score - 1)
        else:
            state.fault_score = min(self.max_bad + 1, state.fault_score + 1)
        if reason is not None:
            self.rejections[reason] += 1
        return reason

    def _verdict(self, state: _StreamState, payload: bytes | bytearray, data_id: int) -> str | None:
        if len(payload) < 2 or profile2_crc(payload, data_id) != payload[0]:
            return "crc"
        counter = counter_of(payload)
        last = state.last_counter
        if last is not None:
            delta = (counter - last) % 16
            if delta == 0:
                return "counter_repeat"
            if delta > self.max_delta:
                state.last_counter = counter
                return "counter_jump"
        state.last_counter = counter
        return None

    def reset(self, can_id: int | None = None) -> None:
        """Forget the counter history of one identifier's stream (or all), e.g. after a bus-off
        recovery or when the sender restarted."""
        if can_id is None:
            self._streams.clear()
        else:
            self._streams.pop(stream_key(can_id), None)
