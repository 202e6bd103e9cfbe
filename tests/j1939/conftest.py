"""J1939 test helpers: a services object on a list "bus", frames built the way another node would."""

from __future__ import annotations

import can
import pytest

from dbc import Codec
from dbc import j1939 as ids
from j1939 import Diagnostics, J1939Services
from j1939.config import ControllerJ1939, EngineJ1939


def request(pgn: int, source: int = 0xF9, destination: int = ids.GLOBAL_ADDRESS) -> can.Message:
    """A Request (PGN 59904) for ``pgn`` as a tool sends it."""
    can_id = ids.make_id(6, 0xEA00, source, destination)
    return can.Message(arbitration_id=can_id, data=pgn.to_bytes(3, "little"), is_extended_id=True)


def claim_frame(name: int, source: int) -> can.Message:
    """An Address Claimed frame of another node (NAME as its 64-bit number)."""
    can_id = ids.make_id(6, 0xEE00, source)
    return can.Message(arbitration_id=can_id, data=name.to_bytes(8, "little"), is_extended_id=True)


def named(codec: Codec, frames: list[can.Message], name: str) -> list[can.Message]:
    return [m for m in frames if codec.name_of(m.arbitration_id) == name]


def settle(services: J1939Services, t0: float = 0.0) -> list[can.Message]:
    """Start the services at ``t0`` and poll past the 250 ms settle time; returns what they sent."""
    out = services.poll(t0)
    out += services.poll(t0 + services.config.settle_s)
    return out


@pytest.fixture
def engine_services(codec: Codec) -> J1939Services:
    return J1939Services(codec, EngineJ1939(), 0x00, transmits=("EEC1", "COMBUSTION"),
                         diagnostics=Diagnostics(codec), engine_hours=lambda: (12.5, 4.2e6))  # fmt: skip


@pytest.fixture
def controller_services(codec: Codec) -> J1939Services:
    diagnostics = Diagnostics(codec)
    return J1939Services(codec, ControllerJ1939(), 0x27, transmits=("SOI_CMD",), diagnostics=diagnostics)
