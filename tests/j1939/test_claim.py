"""Address claim (J1939-81): at start-up, on request, the 250 ms rule, contention by NAME."""

from __future__ import annotations

import can

from dbc import Codec
from dbc import j1939 as ids
from j1939 import ClaimState, J1939Services

from .conftest import claim_frame, named, request, settle

HIGHER_PRIORITY = 1  #: a NAME that beats every NAME of ours


def eec1(codec: Codec) -> can.Message:
    values = {"EngineTorqueMode": 0, "DriversDemandEngPercentTorque": 0, "ActualEngPercentTorque": 0,
              "EngineSpeed": 1200, "SrcAddrssOfCtrllngDvcFrEngCtrl": 249}  # fmt: skip
    return codec.encode("EEC1", values)


def test_the_first_poll_claims_the_preferred_address_to_global(codec: Codec, engine_services) -> None:
    frames = engine_services.poll(0.0)
    claims = named(codec, frames, "ADDRESS_CLAIMED")
    assert [hex(m.arbitration_id) for m in claims] == ["0x18eeff00"]
    assert bytes(claims[0].data) == engine_services.name_bytes


def test_the_first_poll_asks_everybody_for_their_claims(codec: Codec, engine_services) -> None:
    [req] = named(codec, engine_services.poll(0.0), "REQUEST")
    assert int.from_bytes(req.data[:3], "little") == 60928 and (req.arbitration_id >> 8) & 0xFF == 0xFF


def test_no_normal_traffic_within_250_ms_of_the_claim(codec: Codec, engine_services) -> None:
    engine_services.poll(10.0)
    assert engine_services.outgoing(eec1(codec), 10.249) is None
    assert engine_services.outgoing(eec1(codec), 10.250) is not None


def test_a_request_for_address_claimed_is_answered_even_before_the_claim_settles(
    codec: Codec, engine_services
) -> None:
    engine_services.poll(0.0)
    engine_services.on_frame(request(60928))
    claims = named(codec, engine_services.poll(0.1), "ADDRESS_CLAIMED")
    assert [m.arbitration_id for m in claims] == [0x18EEFF00]


def test_losing_to_a_higher_priority_name_moves_an_arbitrary_address_capable_node(
    codec: Codec, controller_services: J1939Services
) -> None:
    settle(controller_services)
    controller_services.on_frame(claim_frame(HIGHER_PRIORITY, 0x27))
    frames = controller_services.poll(1.0)
    assert [m.arbitration_id & 0xFF for m in named(codec, frames, "ADDRESS_CLAIMED")] == [128]
    assert controller_services.address == 128 and not controller_services.may_transmit(1.2)
    assert controller_services.may_transmit(1.25)
    command = codec.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 3, "SOI": -6, "Mode": 1}, source_address=0x27)
    soi = controller_services.outgoing(command, 1.3)
    assert soi is not None and soi.arbitration_id & 0xFF == 128


def test_losing_without_arbitrary_address_capability_sends_cannot_claim_and_stops(
    codec: Codec, engine_services: J1939Services
) -> None:
    settle(engine_services)
    engine_services.on_frame(claim_frame(HIGHER_PRIORITY, 0x00))
    frames = engine_services.poll(1.0)
    assert [m.arbitration_id for m in named(codec, frames, "ADDRESS_CLAIMED")] == [0x18EEFFFE]  # from null
    assert engine_services.claim.state is ClaimState.CANNOT_CLAIM and engine_services.address is None
    assert engine_services.outgoing(eec1(codec), 5.0) is None
    assert named(codec, engine_services.poll(5.0), "DM1") == []  # no DM1 either


def test_a_lower_priority_claim_for_our_address_is_answered_with_our_claim(
    codec: Codec, engine_services: J1939Services
) -> None:
    settle(engine_services)
    engine_services.on_frame(claim_frame((1 << 63) | 999, 0x00))
    frames = engine_services.poll(1.0)
    assert [m.arbitration_id for m in named(codec, frames, "ADDRESS_CLAIMED")] == [0x18EEFF00]
    assert engine_services.address == 0x00 and engine_services.claim.contentions_won == 1


def test_the_peer_is_found_by_the_function_of_its_claimed_name(
    codec: Codec, engine_services: J1939Services, controller_services: J1939Services
) -> None:
    for frame in engine_services.poll(0.0):
        controller_services.on_frame(frame)
    assert controller_services.peer_address() == 0x00  # the engine (function 0)
    for frame in controller_services.poll(0.0):
        engine_services.on_frame(frame)
    assert engine_services.peer_address() == 0x27  # the controller (function 130)


def test_a_node_that_moves_leaves_its_old_address_in_the_table(codec: Codec, engine_services) -> None:
    name = (130 << 40) | 5
    engine_services.on_frame(claim_frame(name, 0x27))
    engine_services.on_frame(claim_frame(name, 0x80))
    assert engine_services.claim.table == {0x80: name}
    engine_services.on_frame(claim_frame(name, ids.NULL_ADDRESS))  # it gave up
    assert engine_services.peer_address() is None


def test_frames_addressed_to_another_node_are_consumed(codec: Codec, engine_services) -> None:
    settle(engine_services)
    to_other = codec.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 3, "SOI": -6, "Mode": 1})
    to_other.arbitration_id = ids.with_destination(to_other.arbitration_id, 0x33)
    assert engine_services.on_frame(to_other) is True
    to_us = codec.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 3, "SOI": -6, "Mode": 1})
    assert engine_services.on_frame(to_us) is False


def test_a_request_for_address_claimed_from_the_null_address_is_answered(codec, engine_services) -> None:
    """A node that has no address yet may ask from 0xFE (J1939-81)."""
    settle(engine_services)
    engine_services.on_frame(request(60928, ids.NULL_ADDRESS))
    claims = named(codec, engine_services.poll(1.0), "ADDRESS_CLAIMED")
    assert [m.arbitration_id for m in claims] == [0x18EEFF00]
