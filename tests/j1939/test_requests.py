"""Request and acknowledgement (J1939-21): every PGN the node sends, identification, hours, NACKs."""

from __future__ import annotations

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dbc import Codec
from dbc import j1939 as ids
from j1939 import BamReassembler, Diagnostics, J1939Services
from j1939.config import EngineJ1939

from .conftest import request, settle
from .test_claim import eec1

TOOL = 0xF9


def answers(services: J1939Services, *frames, now: float = 1.0):
    for frame in frames:
        assert services.on_frame(frame) is True
    return services.poll(now)


@pytest.mark.parametrize("destination", [ids.GLOBAL_ADDRESS, 0x00])
def test_a_request_for_a_sent_pgn_gets_the_last_frame(codec: Codec, engine_services, destination) -> None:
    settle(engine_services)
    sent = engine_services.outgoing(eec1(codec), 0.5)
    [answer] = answers(engine_services, request(61444, TOOL, destination))
    assert (answer.arbitration_id, bytes(answer.data)) == (sent.arbitration_id, bytes(sent.data))


def test_an_addressed_request_for_an_unsupported_pgn_gets_a_nack(codec: Codec, engine_services) -> None:
    settle(engine_services)
    [nack] = answers(engine_services, request(0xFEAA, TOOL, 0x00))
    assert nack.arbitration_id == 0x18E8FF00
    signals = codec.decode(nack).signals
    fields = (signals["ControlByte"], signals["AcknowledgedAddress"], signals["AcknowledgedPGN"])
    assert fields == (1, TOOL, 0xFEAA)
    assert bytes(nack.data) == bytes([1, 0xFF, 0xFF, 0xFF, TOOL, 0xAA, 0xFE, 0x00])


def test_a_global_request_for_an_unsupported_pgn_gets_no_answer(codec: Codec, engine_services) -> None:
    settle(engine_services)
    assert answers(engine_services, request(0xFEAA)) == []


def test_an_e2e_protected_pgn_is_not_replayed_on_request(codec: Codec, engine_services) -> None:
    settle(engine_services)
    engine_services.outgoing(codec.encode("COMBUSTION", {"Cylinder": 1, "Cycle": 5, "CA50": 8, "SOI": -6,
                                                         "CA50Valid": 1, "SoiSource": 0}), 0.5)  # fmt: skip
    assert answers(engine_services, request(0xFF20)) == []
    [ack] = answers(engine_services, request(0xFF20, TOOL, 0x00))
    assert codec.decode(ack).signals["ControlByte"] == 3  # cannot respond


def test_requests_are_not_answered_before_the_claim_settles(codec: Codec, engine_services) -> None:
    engine_services.poll(0.0)
    assert answers(engine_services, request(65259, TOOL, 0x00), now=0.1) == []


def test_engine_hours_are_answered_with_spn_247_and_249(codec: Codec, engine_services) -> None:
    settle(engine_services)
    [hours] = answers(engine_services, request(65253, TOOL, 0x00))
    signals = codec.decode(hours).signals
    assert (hours.arbitration_id, signals["EngineTotalHoursOfOperation"]) == (0x18FEE500, 12.5)
    assert signals["EngineTotalRevolutions"] == 4_200_000


def test_a_node_without_engine_hours_nacks_them(codec: Codec, controller_services) -> None:
    settle(controller_services)
    [nack] = answers(controller_services, request(65253, TOOL, 0x27))
    assert codec.decode(nack).signals["ControlByte"] == 1


@pytest.mark.parametrize(
    "pgn, text",
    [(65259, b"Navistar*Maxxforce 13 HIL*1*1*"), (65242, b"\x01maxxforce-hil 0.1.0*")],
)
def test_identification_longer_than_8_bytes_goes_out_with_bam(
    codec: Codec, engine_services, pgn: int, text: bytes
) -> None:
    settle(engine_services)
    frames = answers(engine_services, request(pgn, TOOL, 0x00))
    for step in range(1, 20):
        frames += engine_services.poll(1.0 + 0.05 * step)
    reassembler = BamReassembler(codec)
    done = [r for r in map(reassembler.on_frame, frames) if r is not None]
    assert done == [(0x00, pgn, text)]


@pytest.mark.parametrize("destination", [ids.GLOBAL_ADDRESS, 0x00])
def test_a_request_for_a_pgn_beyond_18_bits_is_counted_malformed_and_not_answered(
    codec: Codec, engine_services, destination
) -> None:
    settle(
        engine_services
    )  # a random frame on the Request PGN (found by a cangen flood: 0xB7FF18 crashed the NACK)
    assert answers(engine_services, request(0xB7FF18, TOOL, destination)) == []
    assert engine_services.stats["requests_malformed"] == 1


@given(
    pf=st.sampled_from([0xEA, 0xEE, 0xE8, 0xEC, 0xEB]),  # the service PGNs' PF bytes
    destination=st.sampled_from([ids.GLOBAL_ADDRESS, 0x00]),
    source=st.integers(0, 0xFF),
    data=st.binary(min_size=0, max_size=8),
)
@settings(max_examples=300, deadline=None)
def test_settled_services_answer_or_ignore_any_payload_on_a_service_pgn_and_never_raise(
    pf: int, destination: int, source: int, data: bytes
) -> None:
    codec = Codec.default()
    services = J1939Services(codec, EngineJ1939(), 0x00, transmits=("EEC1",), diagnostics=Diagnostics(codec))
    settle(services)
    msg = can.Message(
        arbitration_id=ids.make_id(6, pf << 8, source, destination), data=data, is_extended_id=True
    )
    services.on_frame(msg, now=1.0)
    for answer in services.poll(1.0):
        assert codec.name_of(answer.arbitration_id) is not None
