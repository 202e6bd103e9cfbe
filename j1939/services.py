"""The J1939 services of one node behind two calls: ``on_frame(msg) -> bool`` and ``poll(now)``.

What the node does with it (a few lines): hand every received frame to :meth:`J1939Services.on_frame`
first and skip the frame when it returns ``True`` (a service frame, or a PDU1 frame addressed to
another node); pass every normal frame through :meth:`J1939Services.outgoing` before sending (it
returns ``None`` while the node may not transmit, and puts the claimed source address in); send
what :meth:`J1939Services.poll` returns. ``now`` is the node's clock in seconds: simulated time in
lockstep, wall time in realtime.

Served (J1939-21, -73, -81): address claim and contention; Requests (PGN 59904) global and addressed
for Address Claimed, every PGN the node sends (its last frame), DM1, DM2, DM3 and DM11 (clear, with a
positive ACK on an addressed request), component and software identification and, on the engine,
engine hours; an addressed request for anything else gets a NACK. E2E-protected PGNs are not resent
on request (a repeated frame is a replay every receiver must reject): an addressed request gets
ACK control 3 "cannot respond". DM1 goes out once a second; more than 8 bytes (DM1/DM2 with two or
more DTCs, the identifications) go out with BAM. An addressed request for a message over 8 bytes is
answered with BAM too (no RTS/CTS session).
"""

from __future__ import annotations

import copy
import math
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import can

from dbc import Codec
from dbc import j1939 as ids

from .claim import AddressClaim, ClaimState
from .config import J1939Config
from .diagnostics import Diagnostics
from .tp import BamSender

DM1_PERIOD_S = 1.0  #: J1939-73: DM1 once a second
ACK, NACK, CANNOT_RESPOND = 0, 1, 3
#: Service frames the node consumes whoever sends them.
#: Claims within this time after a Request for Address Claimed are answers to it, s (J1939-21's
#: 200 ms response time, with margin for a busy bus)
CLAIM_ANSWER_S = 0.5
_SERVICE = ("ADDRESS_CLAIMED", "REQUEST", "ACKNOWLEDGEMENT", "TP_CM", "TP_DT", "DM1", "DM2", "DM3", "DM11",
            "COMPONENT_ID", "SOFTWARE_ID", "HOURS")  # fmt: skip


@dataclass(frozen=True)
class Identification:
    """Component identification (make, model, serial number, unit number) and software
    identification fields, as ASCII payloads (J1939-71: fields ended by ``*``)."""

    component: tuple[str, ...]
    software: tuple[str, ...]

    def component_payload(self) -> bytes:
        return "".join(f"{f}*" for f in self.component).encode("ascii")

    def software_payload(self) -> bytes:
        return bytes([len(self.software)]) + "".join(f"{f}*" for f in self.software).encode("ascii")


class J1939Services:
    """Address claim, requests, diagnostics and transport for one node (see the module docstring).

    :param codec: the DBC.
    :param config: NAME and settings.
    :param address: the preferred source address when ``config.address`` is ``None``.
    :param transmits: names of the DBC messages the node sends (answered on request).
    :param diagnostics: the node's DTCs (DM1/DM2/DM3/DM11); ``None``: no diagnostics.
    :param engine_hours: ``() -> (total hours, total revolutions)`` (PGN 65253); ``None``: NACK.
    """

    def __init__(
        self,
        codec: Codec,
        config: J1939Config,
        address: int,
        *,
        transmits: Iterable[str] = (),
        diagnostics: Diagnostics | None = None,
        engine_hours: Callable[[], tuple[float, float]] | None = None,
    ) -> None:
        self.codec = codec
        self.config = config
        self.name = config.name
        self.name_bytes = self.name.to_bytes(codec)
        preferred = address if config.address is None else config.address
        self.claim = AddressClaim(int.from_bytes(self.name_bytes, "little"), preferred,
                                  config.name.arbitrary_address_capable, config.settle_s)  # fmt: skip
        self.diagnostics = diagnostics
        self.engine_hours = engine_hours
        self.identification = Identification(config.component_id, config.software_id)
        self.bam = BamSender(codec, config.bam_interval_s)
        self.stats: Counter[str] = Counter()
        self._by_pgn = {spec.pgn: name for name, spec in codec.specs.items()}
        self._pgn = {name: spec.pgn for name, spec in codec.specs.items()}
        self._service = frozenset(self._pgn[n] for n in _SERVICE)
        self._transmits = {self._pgn[n]: n for n in transmits}
        self._last: dict[int, can.Message] = {}
        self._claims: list[int] = []  #: source addresses to send our claim from, at the next poll
        self._requests: list[tuple[int, int, bool]] = []  #: (PGN, requester, addressed)
        self._started = False
        self._claims_asked_at = -math.inf  #: when a Request for Address Claimed was last seen or sent
        self._restarted: list[int] = []  #: addresses whose known NAME claimed again unasked
        self._claimed_pgn_bytes = self._pgn["ADDRESS_CLAIMED"].to_bytes(3, "little")
        self._now = 0.0
        self._next_dm1: float | None = None

    # -- state -----------------------------------------------------------------------------------
    @property
    def address(self) -> int | None:
        """Our source address (``None`` after a Cannot Claim)."""
        return self.claim.address

    def may_transmit(self, now: float) -> bool:
        """Whether normal traffic may go out now (the claim has settled)."""
        return self.claim.may_transmit(now)

    def peer_address(self, function: int | None = None) -> int | None:
        """The address of the node whose claimed NAME has ``function`` (default: the configured
        ``peer_function``), or ``None`` when no such claim was seen."""
        return self.claim.address_of(self.config.peer_function if function is None else function)

    def restarted_peers(self) -> list[int]:
        """Addresses whose node started again since the last call: a claim of the NAME already known
        at that address that no Request for Address Claimed asked for (within
        :data:`CLAIM_ANSWER_S`); a node claims its address at power-up (J1939-81)."""
        out, self._restarted = self._restarted, []
        return out

    def next_due(self) -> float | None:
        """The earliest time :meth:`poll` has something to send (``None``: only on a frame)."""
        claimed = self.claim.state is ClaimState.CLAIMED
        sending = (self.bam.next_due(), self._next_dm1) if claimed else ()  # nothing else before a claim
        times = [t for t in (self.claim.settles_at(), *sending) if t is not None]
        if self._claims or self._requests or not self._started:
            times.append(self._now)
        return min(times) if times else None

    def summary(self) -> dict[str, Any]:
        """What the node's exit summary reports."""
        return {
            "address": self.address,
            "state": self.claim.state.value,
            "name": f"0x{self.claim.name:016X}",
            "contentions_won": self.claim.contentions_won,
            "contentions_lost": self.claim.contentions_lost,
            "peers": {f"0x{a:02X}": f"0x{n:016X}" for a, n in sorted(self.claim.table.items())},
            "frames": dict(sorted(self.stats.items())),
            "active_dtcs": [[d.spn, d.fmi, d.occurrences] for d in self.diagnostics.active()]
            if self.diagnostics is not None else [],
        }  # fmt: skip

    # -- frames in -------------------------------------------------------------------------------
    def on_frame(self, msg: can.Message, now: float | None = None) -> bool:
        """Handle a received frame (``now``: the services' clock, default the last :meth:`poll`'s);
        ``True`` when it was for the services (or addressed to another node) and the node must not
        look at it."""
        if not msg.is_extended_id or msg.is_error_frame:
            return False
        now = self._now if now is None else now
        frame = ids.unpack(msg.arbitration_id)
        if frame.pgn == self._pgn["REQUEST"] and bytes(msg.data[:3]) == self._claimed_pgn_bytes:
            self._claims_asked_at = now  # to any node: the claims that follow are answers
        if ids.is_pdu1(msg.arbitration_id) and frame.destination not in (ids.GLOBAL_ADDRESS, self.address):
            self.stats["to_other_nodes"] += 1  # the node counts these as frames not for it
            return True
        if frame.pgn not in self._service:
            return False
        name = self._by_pgn[frame.pgn]
        data = bytes(msg.data)
        if name == "ADDRESS_CLAIMED" and len(data) == 8:
            self.stats["claims_received"] += 1
            other = int.from_bytes(data, "little")
            known = self.claim.table.get(frame.source_address) == other
            if known and now - self._claims_asked_at > CLAIM_ANSWER_S:
                self._restarted.append(frame.source_address)  # J1939-81: a node claims as it starts
            self._claims += self.claim.on_claim(frame.source_address, other, now)
        elif name == "REQUEST" and len(data) >= 3:
            pgn = int.from_bytes(data[:3], "little")
            if pgn > ids.PGN_MAX:
                self.stats["requests_malformed"] += 1  # no such parameter group: nothing to answer or NACK
                return True
            addressed = frame.destination != ids.GLOBAL_ADDRESS
            self._requests.append((pgn, frame.source_address, addressed))
        return True

    # -- frames out ------------------------------------------------------------------------------
    def outgoing(self, msg: can.Message, now: float) -> can.Message | None:
        """A normal frame of the node, from our address, or ``None`` while we may not transmit."""
        if not self.may_transmit(now):
            self.stats["held_before_claim"] += 1
            return None
        address = self.claim.address
        assert address is not None
        if msg.arbitration_id & 0xFF != address:
            msg.arbitration_id = ids.with_source_address(msg.arbitration_id, address)
        pgn = ids.unpack(msg.arbitration_id).pgn
        if pgn in self._transmits:
            self._last[pgn] = msg
        return msg

    def poll(self, now: float) -> list[can.Message]:
        """The service frames due at ``now``: claims, answers to requests, DM1, BAM packets."""
        self._now = now
        out: list[can.Message] = []
        starting = not self._started
        if starting:
            self._started = True
            self._claims += self.claim.start(now)
        for sa in self._claims:
            if sa == self.claim.address:
                self.claim.sent(now)
            out.append(self._frame("ADDRESS_CLAIMED", self.name_bytes, sa, now))
            self.stats["claims_sent" if sa != ids.NULL_ADDRESS else "cannot_claim_sent"] += 1
        self._claims.clear()
        if starting:
            out.append(self._request(self._pgn["ADDRESS_CLAIMED"], now))  # learn the others' claims
            self._claims_asked_at = now
        requests, self._requests = self._requests, []
        for pgn, requester, addressed in requests:
            out += self._answer(pgn, requester, addressed, now)
        may = self.may_transmit(now)
        if may and self.diagnostics is not None:
            self.diagnostics.expire(now)
            if self._next_dm1 is None:
                self._next_dm1 = now
            if now >= self._next_dm1:
                self._next_dm1 = max(self._next_dm1 + DM1_PERIOD_S, now)
                out += self._diagnostic("DM1", self.diagnostics.active(), now)
        if self.claim.address is not None and self.claim.state is ClaimState.CLAIMED:
            out += self.bam.poll(now, self.claim.address)
        return out

    def _answer(self, pgn: int, requester: int, addressed: bool, now: float) -> list[can.Message]:
        name = self._by_pgn.get(pgn)
        if name == "ADDRESS_CLAIMED":
            self.stats["requests_answered"] += 1
            return [self._frame(name, self.name_bytes, sa, now) for sa in self.claim.on_request()]
        if not self.may_transmit(now):
            self.stats["requests_before_claim"] += 1
            return []
        answer = self._serve(name, pgn, requester, addressed, now)
        if answer is not None:
            self.stats["requests_answered"] += 1
            return answer
        control = CANNOT_RESPOND if pgn in self._transmits else NACK
        self.stats["requests_cannot_respond" if control == CANNOT_RESPOND else "requests_unsupported"] += 1
        return [self._ack(control, pgn, requester, now)] if addressed else []

    def _serve(self, name: str | None, pgn: int, requester: int, addressed: bool,
               now: float) -> list[can.Message] | None:  # fmt: skip
        """The answer to a request the node serves, or ``None`` (not served: NACK / cannot respond)."""
        diag = self.diagnostics
        if name == "DM1" and diag is not None:
            return self._diagnostic("DM1", diag.active(), now)
        if name == "DM2" and diag is not None:
            return self._diagnostic("DM2", diag.previously_active(), now)
        if name in ("DM3", "DM11") and diag is not None:
            (diag.clear_previously_active if name == "DM3" else diag.clear_active)()
            return [self._ack(ACK, pgn, requester, now)] if addressed else []
        if name == "COMPONENT_ID":
            return self._payload(name, self.identification.component_payload(), now)
        if name == "SOFTWARE_ID":
            return self._payload(name, self.identification.software_payload(), now)
        if name == "HOURS" and self.engine_hours is not None:
            hours, revolutions = self.engine_hours()
            values = self.codec.saturate(name, {"EngineTotalHoursOfOperation": hours,
                                                "EngineTotalRevolutions": revolutions})  # fmt: skip
            return [self._encode(name, values, now)]
        last = self._last.get(pgn)
        if last is not None and not self.codec.spec(self._transmits[pgn]).is_protected:
            again = copy.copy(last)
            again.timestamp = now
            return [again]
        return None

    def _diagnostic(self, name: str, dtcs: list, now: float) -> list[can.Message]:
        assert self.diagnostics is not None
        payload = self.diagnostics.payload(dtcs)
        if len(payload) > 8 and self.bam.busy(self._pgn[name]):
            return []  # the previous one is still on its way
        self.stats[f"{name}_sent"] += 1
        return self._payload(name, payload, now)

    def _payload(self, name: str, payload: bytes, now: float) -> list[can.Message]:
        """One frame (padded with 0xFF) up to 8 bytes, else a BAM session."""
        if len(payload) > 8:
            self.bam.send(self._pgn[name], payload, now)
            assert self.claim.address is not None
            return self.bam.poll(now, self.claim.address)
        assert self.claim.address is not None
        return [self._frame(name, payload.ljust(8, b"\xff"), self.claim.address, now)]

    def _ack(self, control: int, pgn: int, requester: int, now: float) -> can.Message:
        self.stats["nacks_sent" if control else "acks_sent"] += 1
        values = {"ControlByte": control, "GroupFunctionValue": 0xFF, "AcknowledgedAddress": requester,
                  "AcknowledgedPGN": pgn}  # fmt: skip
        return self._encode("ACKNOWLEDGEMENT", values, now)

    def _request(self, pgn: int, now: float) -> can.Message:
        sa = self.claim.address if self.claim.address is not None else ids.NULL_ADDRESS
        msg = self.codec.encode("REQUEST", {"RequestedPGN": pgn}, timestamp=now)
        msg.arbitration_id = (msg.arbitration_id & ~0xFF) | sa  # the null address before a claim
        return msg

    def _encode(self, name: str, values: dict[str, float], now: float) -> can.Message:
        assert self.claim.address is not None
        return self.codec.encode(name, values, source_address=self.claim.address, timestamp=now)

    def _frame(self, name: str, data: bytes, source_address: int, now: float) -> can.Message:
        """A service frame with given data bytes (the identifier is the DBC's, from ``source_address``,
        which may be the null address for a Cannot Claim)."""
        can_id = (self.codec.spec(name).frame_id & ~0xFF) | source_address
        return can.Message(arbitration_id=can_id, is_extended_id=True, data=data, timestamp=now)
