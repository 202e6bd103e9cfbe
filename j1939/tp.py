"""The broadcast transport protocol (BAM, SAE J1939-21): messages of 9..1785 bytes to global.

A TP_CM frame (control byte 32 = BAM, total size, packet count, 0xFF, the PGN) announces the message,
then TP_DT frames carry it 7 bytes at a time (sequence number 1..n, the last packet padded with
0xFF), :attr:`BamSender.interval_s` apart (J1939-21: 50..200 ms). One session per sender at a time:
messages queue behind each other. Both frame layouts are the DBC's (``TP_CM``, ``TP_DT``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import can

from dbc import Codec

BAM = 32  #: TP_CM control byte of a broadcast announce
MAX_BYTES = 1785
PACKET_BYTES = 7
INTERVAL_S = 0.05  #: spacing of TP_DT packets (and of the first after TP_CM), s


@dataclass
class _Session:
    pgn: int
    data: bytes
    packets: int
    sent: int = -1  #: -1: TP_CM not sent yet
    due: float = 0.0


@dataclass
class BamSender:
    """Queues messages and sends them as BAM sessions, one packet per due time.

    :param codec: the DBC (TP_CM and TP_DT layouts).
    :param interval_s: time between TP_CM and the first TP_DT and between TP_DT packets, s.
    """

    codec: Codec
    interval_s: float = INTERVAL_S
    _queue: deque[_Session] = field(default_factory=deque)

    def __post_init__(self) -> None:
        if not 0.05 <= self.interval_s <= 0.2:
            got = f"{self.interval_s:g}"
            raise ValueError(f"BAM packet interval: expected 0.05..0.2 s (J1939-21), but got {got}")

    def send(self, pgn: int, data: bytes, now: float) -> None:
        """Queue ``data`` (9..1785 bytes) of parameter group ``pgn``; the announce goes out at the
        next :meth:`poll` at or after ``now`` (or after the session in progress)."""
        if not 8 < len(data) <= MAX_BYTES:
            raise ValueError(f"BAM: expected 9..{MAX_BYTES} data bytes, but got {len(data)}")
        self._queue.append(_Session(pgn, bytes(data), math.ceil(len(data) / PACKET_BYTES), due=now))

    def busy(self, pgn: int | None = None) -> bool:
        """Whether a session (of ``pgn``, or any) is queued or in progress."""
        return any(pgn is None or s.pgn == pgn for s in self._queue)

    def next_due(self) -> float | None:
        return self._queue[0].due if self._queue else None

    def poll(self, now: float, source_address: int) -> list[can.Message]:
        """The frames due at ``now`` from ``source_address`` (at most one per session step)."""
        out: list[can.Message] = []
        while self._queue and self._queue[0].due <= now:
            session = self._queue[0]
            if session.sent < 0:
                out.append(self._cm(session, source_address, now))
            else:
                out.append(self._dt(session, session.sent + 1, source_address, now))
            session.sent += 1
            if session.sent >= session.packets:
                self._queue.popleft()
                if self._queue:
                    self._queue[0].due = max(self._queue[0].due, now + self.interval_s)
                continue
            session.due = now + self.interval_s  # from the packet's actual send time: never closer
            break
        return out

    def _cm(self, s: _Session, sa: int, now: float) -> can.Message:
        values = {"ControlByte": BAM, "TotalMessageSize": len(s.data), "TotalPackets": s.packets,
                  "MaxPackets": 0xFF, "PacketedPGN": s.pgn}  # fmt: skip
        return self.codec.encode("TP_CM", values, source_address=sa, timestamp=now)  # DBC: to global

    def _dt(self, s: _Session, sequence: int, sa: int, now: float) -> can.Message:
        chunk = s.data[(sequence - 1) * PACKET_BYTES : sequence * PACKET_BYTES].ljust(PACKET_BYTES, b"\xff")
        values = {"SequenceNumber": sequence, "PacketData": int.from_bytes(chunk, "little")}
        return self.codec.encode("TP_DT", values, source_address=sa, timestamp=now)


@dataclass
class BamReassembler:
    """Receives BAM sessions (any sender) and returns each complete message once.

    :meth:`on_frame` returns ``(source address, PGN, data)`` when a session completes, else ``None``.
    A new announce from a sender aborts its unfinished session; a packet out of sequence aborts it.
    """

    codec: Codec
    _open: dict[int, tuple[int, int, int, bytearray, int]] = field(default_factory=dict)

    def on_frame(self, msg: can.Message) -> tuple[int, int, bytes] | None:
        name = self.codec.name_of(msg.arbitration_id) if msg.is_extended_id else None
        sa = msg.arbitration_id & 0xFF
        if name == "TP_CM":
            s = self.codec.decode(msg).signals
            if int(s["ControlByte"]) == BAM:
                self._open[sa] = (int(s["PacketedPGN"]), int(s["TotalMessageSize"]), int(s["TotalPackets"]),
                                  bytearray(), 0)  # fmt: skip
            return None
        if name != "TP_DT" or sa not in self._open:
            return None
        pgn, size, packets, data, last = self._open[sa]
        s = self.codec.decode(msg).signals
        sequence = int(s["SequenceNumber"])
        if sequence != last + 1:
            del self._open[sa]
            return None
        data += int(s["PacketData"]).to_bytes(PACKET_BYTES, "little")
        if sequence < packets:
            self._open[sa] = (pgn, size, packets, data, sequence)
            return None
        del self._open[sa]
        return sa, pgn, bytes(data[:size])
