"""Receivers reject wrong CRCs, repeated counters and jumps, with hysteresis, and count every rejection."""

from __future__ import annotations

import pytest

from dbc import Codec, E2EReceiver

VALUES = {"Cylinder": 1, "Cycle": 1, "CA50": 8.0, "SOI": -5.0, "CA50Valid": 1, "SoiSource": 0}


@pytest.fixture
def sender() -> Codec:
    return Codec()


def _frame(sender: Codec, counter: int | None = None) -> bytes:
    return bytes(sender.encode("COMBUSTION", VALUES, counter=counter).data)


def _check(rx: E2EReceiver, sender: Codec, payload: bytes) -> str | None:
    spec = sender.spec("COMBUSTION")
    return rx.check(spec.frame_id, payload, spec.e2e_data_id)


def test_consecutive_counters_with_good_crc_are_accepted(sender: Codec) -> None:
    rx = E2EReceiver()
    assert [_check(rx, sender, _frame(sender)) for _ in range(40)] == [None] * 40


def test_wrong_crc_is_rejected_and_counted(sender: Codec) -> None:
    rx = E2EReceiver()
    payload = bytearray(_frame(sender))
    payload[0] ^= 0x01
    assert _check(rx, sender, bytes(payload)) == "crc"
    assert rx.rejections["crc"] == 1


def test_flipped_payload_bit_breaks_the_crc(sender: Codec) -> None:
    rx = E2EReceiver()
    payload = bytearray(_frame(sender))
    payload[5] ^= 0x10
    assert _check(rx, sender, bytes(payload)) == "crc"


def test_wrong_data_id_breaks_the_crc(sender: Codec) -> None:
    rx = E2EReceiver()
    spec = sender.spec("COMBUSTION")
    assert rx.check(spec.frame_id, _frame(sender), spec.e2e_data_id + 1) == "crc"


def test_repeated_counter_is_rejected(sender: Codec) -> None:
    rx = E2EReceiver()
    payload = _frame(sender)
    assert _check(rx, sender, payload) is None
    assert _check(rx, sender, payload) == "counter_repeat"
    assert rx.rejections["counter_repeat"] == 1


def test_counter_jump_beyond_max_delta_is_rejected(sender: Codec) -> None:
    rx = E2EReceiver(max_delta=3)
    assert _check(rx, sender, _frame(sender, counter=0)) is None
    assert _check(rx, sender, _frame(sender, counter=5)) == "counter_jump"


def test_counter_gap_within_max_delta_is_accepted(sender: Codec) -> None:
    rx = E2EReceiver(max_delta=3)
    assert _check(rx, sender, _frame(sender, counter=14)) is None
    assert _check(rx, sender, _frame(sender, counter=1)) is None  # 14 -> 1 is +3 modulo 16


def test_after_repeated_faults_good_frames_are_held_invalid_until_recovered(sender: Codec) -> None:
    rx = E2EReceiver(max_delta=1, max_bad=3)
    assert _check(rx, sender, _frame(sender, counter=0)) is None
    for counter in (5, 10, 15):  # three jumps
        assert _check(rx, sender, _frame(sender, counter=counter)) == "counter_jump"
    assert _check(rx, sender, _frame(sender, counter=0)) == "hysteresis"
    assert _check(rx, sender, _frame(sender, counter=1)) is None
    assert rx.rejections == {"counter_jump": 3, "hysteresis": 1}


def test_streams_are_tracked_per_source_address(sender: Codec) -> None:
    rx = E2EReceiver()
    spec = sender.spec("COMBUSTION")
    payload = _frame(sender, counter=4)
    assert rx.check(spec.frame_id, payload, spec.e2e_data_id) is None
    assert rx.check(spec.frame_id + 1, payload, spec.e2e_data_id) is None


@pytest.mark.parametrize("priority", [0, 1, 2, 4, 5, 6, 7])
def test_a_replayed_frame_with_other_priority_bits_is_still_a_repeat(sender: Codec, priority: int) -> None:
    """Messages are matched by PGN and source address, so their E2E state is kept per the same:
    the priority bits (and bits above the 29) do not open a fresh stream."""
    rx = E2EReceiver()
    spec = sender.spec("SOI_CMD")
    msg = sender.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 5, "SOI": -4.0, "Mode": 1}, source_address=0x27)
    payload = bytes(msg.data)
    assert rx.check(msg.arbitration_id, payload, spec.e2e_data_id) is None
    replay_id = (msg.arbitration_id & ~(0x7 << 26)) | (priority << 26)
    assert rx.check(replay_id, payload, spec.e2e_data_id) == "counter_repeat"


def test_the_same_pgn_from_another_source_address_is_another_stream(sender: Codec) -> None:
    rx = E2EReceiver()
    spec = sender.spec("SOI_CMD")
    msg = sender.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 5, "SOI": -4.0, "Mode": 1}, source_address=0x27)
    payload = bytes(msg.data)
    assert rx.check(msg.arbitration_id, payload, spec.e2e_data_id) is None
    assert rx.check((msg.arbitration_id & ~0xFF) | 0x28, payload, spec.e2e_data_id) is None
