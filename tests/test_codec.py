"""The codec round-trips every signal at its resolution, owns the E2E fields, and errors clearly."""

from __future__ import annotations

import can
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from dbc import Codec, DecodeError, EncodeError, UnknownMessageError, profile2_crc
from dbc.codec import E2E_SIGNALS


def _cases(codec: Codec):
    for message in codec.database.messages:
        for signal in message.signals:
            if codec.spec(message.name).is_protected and signal.name in E2E_SIGNALS:
                continue
            if signal.is_multiplexer:
                continue
            yield pytest.param(message.name, signal.name, id=f"{message.name}.{signal.name}")


def _base_values(codec: Codec, message_name: str, signal_name: str) -> dict[str, float]:
    message = codec.database.get_message_by_name(message_name)
    values: dict[str, float] = {}
    signal = message.get_signal_by_name(signal_name)
    mux_value = signal.multiplexer_ids[0] if signal.multiplexer_ids else 0
    for other in message.signals:
        if codec.spec(message_name).is_protected and other.name in E2E_SIGNALS:
            continue
        if other.is_multiplexer:
            values[other.name] = mux_value
            continue
        if other.multiplexer_ids and mux_value not in other.multiplexer_ids:
            continue
        values[other.name] = other.minimum if other.minimum is not None else 0
    return values


@pytest.mark.parametrize("message_name, signal_name", list(_cases(Codec.default())))
def test_every_signal_round_trips_at_its_resolution_limit(
    codec: Codec, message_name: str, signal_name: str
) -> None:
    signal = codec.database.get_message_by_name(message_name).get_signal_by_name(signal_name)
    lo, hi, step = signal.minimum, signal.maximum, signal.scale
    for value in (lo, lo + step, (lo + hi) / 2, hi - step, hi):
        values = _base_values(codec, message_name, signal_name)
        values[signal_name] = value
        decoded = codec.decode(codec.encode(message_name, values)).signals[signal_name]
        assert decoded == pytest.approx(value, abs=step / 2 + 1e-12 + 1e-15 * abs(value))


def test_a_value_between_two_steps_rounds_to_the_nearest_step(codec: Codec) -> None:
    frame = codec.encode(
        "COMBUSTION", {"Cylinder": 1, "Cycle": 1, "CA50": 8.1249, "SOI": -5.0, "CA50Valid": 1, "SoiSource": 0}
    )
    assert codec.decode(frame).signals["CA50"] == pytest.approx(8.12, abs=1e-9)


def test_unused_bits_are_sent_as_ones(codec: Codec) -> None:
    frame = codec.encode(
        "IC1",
        {
            "EngIntakeManifold1Press": 100,
            "EngIntakeManifold1Temp": 27,
            "EngAirInletPress": 100,
            "EngExhaustGasTemp": 500,
        },
    )
    assert frame.data[0] == 0xFF and frame.data[7] == 0xFF


def test_codec_fills_counter_and_crc_of_protected_messages(codec: Codec) -> None:
    local = Codec()
    values = {"Cylinder": 3, "Cycle": 7, "SOI": -4.5, "Mode": 1}
    first, second = (local.encode("SOI_CMD", values) for _ in range(2))
    assert (first.data[1] & 0xF, second.data[1] & 0xF) == (0, 1)
    data_id = local.spec("SOI_CMD").e2e_data_id
    assert first.data[0] == profile2_crc(first.data, data_id)


def test_counter_wraps_modulo_16(codec: Codec) -> None:
    local = Codec()
    values = {"Cylinder": 1, "Cycle": 1, "SOI": 0.0, "Mode": 1}
    counters = [local.encode("SOI_CMD", values).data[1] & 0xF for _ in range(18)]
    assert counters == list(range(16)) + [0, 1]


def test_table_crc_equals_cantools_autosar_profile2(codec: Codec) -> None:
    for seed in range(200):
        payload = bytes((seed * 37 + i * 101) & 0xFF for i in range(8))
        for data_id in (0, 32, 64, 239, 255):
            assert profile2_crc(payload, data_id) == compute_profile2_crc(payload, data_id)


def test_caller_may_not_set_the_crc(codec: Codec) -> None:
    with pytest.raises(EncodeError, match=r"SOI_CMD.CRC: filled by the codec"):
        codec.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 1, "SOI": 0.0, "Mode": 1, "CRC": 3})


def test_out_of_range_value_names_message_and_signal(codec: Codec) -> None:
    with pytest.raises(EncodeError, match=r"SOI_CMD: .*SOI"):
        codec.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 1, "SOI": 999.0, "Mode": 1})


def test_unknown_message_name_is_an_unknown_message_error(codec: Codec) -> None:
    with pytest.raises(UnknownMessageError, match=r"but got 'EEC9'"):
        codec.spec("EEC9")


def test_decode_matches_by_pgn_whatever_the_source_address(codec: Codec) -> None:
    frame = codec.encode("SOI_CMD", {"Cylinder": 2, "Cycle": 9, "SOI": -3.0, "Mode": 2}, source_address=0x42)
    decoded = codec.decode(frame)
    assert (decoded.name, decoded.source_address, frame.arbitration_id) == ("SOI_CMD", 0x42, 0x0CEF0042)


def test_decode_matches_whatever_the_priority(codec: Codec) -> None:
    frame = can.Message(arbitration_id=0x18F00400, data=bytes([0xFF] * 3 + [0xE0, 0x15] + [0xFF] * 3))
    assert codec.decode(frame).name == "EEC1"


def test_decode_of_an_unknown_id_is_an_unknown_message_error(codec: Codec) -> None:
    with pytest.raises(UnknownMessageError, match="0x123"):
        codec.decode(can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(8)))


def test_decode_of_a_short_frame_is_a_decode_error(codec: Codec) -> None:
    with pytest.raises(DecodeError, match="EEC1: expected 8 data bytes, but got 3"):
        codec.decode(can.Message(arbitration_id=0x0CF00400, data=bytes(3)))


def test_invalid_source_address_is_refused(codec: Codec) -> None:
    with pytest.raises(EncodeError, match="source address: expected 0..253, but got 255"):
        codec.encode("SOI_CMD", {"Cylinder": 1, "Cycle": 1, "SOI": 0.0, "Mode": 1}, source_address=0xFF)


def _random_values(codec: Codec, name: str, rng) -> dict[str, float]:
    message = codec.database.get_message_by_name(name)
    mux = next((s for s in message.signals if s.is_multiplexer), None)
    page = None
    if mux is not None:
        ids = sorted({i for s in message.signals for i in (s.multiplexer_ids or [])})
        page = ids[int(rng.integers(len(ids)))]
    values: dict[str, float] = {}
    for signal in message.signals:
        if signal.is_multiplexer:
            values[signal.name] = page
        elif signal.multiplexer_ids and page not in signal.multiplexer_ids:
            continue
        else:
            raw = int(rng.integers(0, 1 << signal.length))
            if signal.is_signed and raw >= 1 << (signal.length - 1):
                raw -= 1 << signal.length
            value = raw * signal.scale + signal.offset
            values[signal.name] = min(max(value, signal.minimum), signal.maximum)
    return values


@pytest.mark.parametrize("name", sorted(Codec.default().specs))
def test_compiled_packer_matches_cantools_bit_for_bit(codec: Codec, name: str) -> None:
    import numpy as np

    rng = np.random.default_rng(7)
    message = codec.database.get_message_by_name(name)
    packer = codec._compiled[name]
    for _ in range(300):
        values = _random_values(codec, name, rng)
        ours = packer.encode(values)
        assert ours == message.encode(values, padding=True, strict=True)
        decoded = packer.decode(ours)
        reference = message.decode(ours, decode_choices=False)
        assert decoded.keys() == reference.keys()
        for key, value in reference.items():
            assert decoded[key] == pytest.approx(value, rel=1e-12, abs=1e-12)
