"""Pure SAE J1939 identifier helpers (29-bit CAN IDs).

A J1939 identifier is ``priority(3) | R(1) | DP(1) | PF(8) | PS(8) | SA(8)``. For PDU1 formats
(PF < 240) PS is a destination address and not part of the PGN; for PDU2 (PF >= 240) PS is the
group extension.
"""

from __future__ import annotations

from typing import NamedTuple

#: Mask of the bits that identify a parameter group (R, DP, PF, PS) regardless of priority and SA.
PG_MASK = 0x03FFFF00
GLOBAL_ADDRESS = 0xFF
PGN_MAX = 0x3FFFF  #: the largest parameter group number (18 bits: EDP, DP, PF, PS)
NULL_ADDRESS = 0xFE


class FrameId(NamedTuple):
    priority: int
    pgn: int
    destination: int
    source_address: int


def unpack(can_id: int) -> FrameId:
    """Split a 29-bit J1939 identifier into priority, PGN, destination and source address."""
    priority = (can_id >> 26) & 0x7
    dp_pf = (can_id >> 16) & 0x3FF
    pf = dp_pf & 0xFF
    ps = (can_id >> 8) & 0xFF
    source_address = can_id & 0xFF
    if pf < 240:
        return FrameId(priority, dp_pf << 8, ps, source_address)
    return FrameId(priority, (dp_pf << 8) | ps, GLOBAL_ADDRESS, source_address)


def with_source_address(can_id: int, source_address: int) -> int:
    """Return ``can_id`` with its source address replaced.

    :raises ValueError: when ``source_address`` is not 0..253 (254 null and 255 global are not
        valid senders).
    """
    if not 0 <= source_address <= 0xFD:
        raise ValueError(f"source address: expected 0..253, but got {source_address}")
    return (can_id & ~0xFF) | source_address


def group_key(can_id: int) -> int:
    """The part of an identifier a J1939 decoder matches on: PGN plus destination, no priority, no SA."""
    return can_id & PG_MASK


def is_pdu1(can_id: int) -> bool:
    """Whether the identifier is PDU1 (PF < 240: the PS byte is a destination address)."""
    return ((can_id >> 16) & 0xFF) < 240


def with_destination(can_id: int, destination: int = GLOBAL_ADDRESS) -> int:
    """Return the PDU1 identifier ``can_id`` sent to ``destination`` (0..255).

    :raises ValueError: ``can_id`` is PDU2 (it has no destination) or ``destination`` is not 0..255.
    """
    if not is_pdu1(can_id):
        raise ValueError(f"identifier 0x{can_id:X}: expected a PDU1 (destination-specific) PGN")
    if not 0 <= destination <= 0xFF:
        raise ValueError(f"destination address: expected 0..255, but got {destination}")
    return (can_id & ~0xFF00) | (destination << 8)


def make_id(priority: int, pgn: int, source_address: int, destination: int = GLOBAL_ADDRESS) -> int:
    """The 29-bit identifier of ``pgn`` at ``priority`` from ``source_address`` (to ``destination`` for
    a PDU1 PGN; ignored for PDU2)."""
    can_id = ((priority & 0x7) << 26) | ((pgn & PGN_MAX) << 8) | (source_address & 0xFF)
    return with_destination(can_id, destination) if is_pdu1(can_id) else can_id
