"""bench.buslog: one decoder for every bus log the bench reads (any python-can format, shared codec)."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from bench.buslog import CycleUnwrapper, FrameCounts, decode_frames, read_log
from dbc import Codec

AIRPATH = dict(IntakeManifoldPressure=150.0, IntakeManifoldTemp=300.0, IntakeO2Fraction=0.2,
               ExhaustO2Fraction=0.1, EquivalenceRatio=0.7)  # fmt: skip
COMBUSTION = dict(Cylinder=1, Cycle=7, CA50=8.0, SOI=-5.0, CA50Valid=1, SoiSource=0)


@pytest.fixture
def codec() -> Codec:
    return Codec()


def _decode(frames: list[can.Message], **kwargs: object) -> tuple[list[str], FrameCounts]:
    counts = FrameCounts()
    names = [d.name for d in decode_frames(frames, Codec(), counts=counts, **kwargs)]  # type: ignore[arg-type]
    return names, counts


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".log", ".csv"])
def test_any_python_can_log_format_reads_back_the_same_decoded_frames(
    codec: Codec, tmp_path: Path, suffix: str
) -> None:
    frames = [
        codec.encode("AIRPATH", AIRPATH, timestamp=1.0),
        codec.encode("COMBUSTION", COMBUSTION, timestamp=1.5),
    ]
    path = tmp_path / f"run{suffix}"
    with can.Logger(str(path)) as logger:
        for msg in frames:
            logger.on_message_received(msg)
    decoded = list(decode_frames(read_log(path)))
    assert [d.name for d in decoded] == ["AIRPATH", "COMBUSTION"]
    assert decoded[1].timestamp - decoded[0].timestamp == pytest.approx(0.5)  # some formats store offsets
    assert decoded[0].signals["IntakeManifoldPressure"] == pytest.approx(150.0)
    assert decoded[1].signals["CA50"] == pytest.approx(8.0)


def test_foreign_and_non_data_frames_are_counted_not_decoded(codec: Codec) -> None:
    frames = [
        can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x00", timestamp=0.5),
        can.Message(arbitration_id=0x1ABCDEF0, is_extended_id=True, data=b"\x00" * 8, timestamp=0.6),
        can.Message(is_error_frame=True, timestamp=0.7),
        codec.encode("AIRPATH", AIRPATH, timestamp=0.8),
    ]
    names, counts = _decode(frames)
    assert names == ["AIRPATH"]
    assert (counts.total, counts.unknown, counts.non_data) == (4, 2, 1)
    assert counts.first_timestamp == 0.5
    assert counts.as_dict()["per_message"] == {"AIRPATH": 1}
    assert "first_timestamp" not in counts.as_dict()


def test_e2e_rejected_frames_are_dropped_and_counted_by_reason(codec: Codec) -> None:
    good = codec.encode("COMBUSTION", COMBUSTION, timestamp=1.0)
    repeat = can.Message(
        arbitration_id=good.arbitration_id, is_extended_id=True, data=good.data, timestamp=1.1
    )
    bad = bytearray(codec.encode("COMBUSTION", COMBUSTION, timestamp=1.2).data)
    bad[0] ^= 0xFF
    crc = can.Message(arbitration_id=good.arbitration_id, is_extended_id=True, data=bytes(bad), timestamp=1.2)
    names, counts = _decode([good, repeat, crc])
    assert names == ["COMBUSTION"]
    assert counts.e2e_rejected == {"counter_repeat": 1, "crc": 1}


def test_without_e2e_every_well_formed_frame_is_decoded(codec: Codec) -> None:
    good = codec.encode("COMBUSTION", COMBUSTION, timestamp=1.0)
    repeat = can.Message(
        arbitration_id=good.arbitration_id, is_extended_id=True, data=good.data, timestamp=1.1
    )
    names, counts = _decode([good, repeat], e2e=False)
    assert names == ["COMBUSTION", "COMBUSTION"] and not counts.e2e_rejected


def test_a_frame_of_the_wrong_length_is_a_decode_error(codec: Codec) -> None:
    air = codec.encode("AIRPATH", AIRPATH, timestamp=1.0)
    short = can.Message(
        arbitration_id=air.arbitration_id, is_extended_id=True, data=air.data[:3], timestamp=1.0
    )
    names, counts = _decode([short])
    assert names == [] and counts.decode_errors == 1


def test_names_limits_what_is_decoded(codec: Codec) -> None:
    frames = [
        codec.encode("AIRPATH", AIRPATH, timestamp=1.0),
        codec.encode("COMBUSTION", COMBUSTION, timestamp=1.1),
    ]
    names, counts = _decode(frames, names={"COMBUSTION"})
    assert names == ["COMBUSTION"] and counts.total == 2


def test_cycle_counter_unwraps_forward_at_the_modulo() -> None:
    unwrap = CycleUnwrapper(65536)
    assert [unwrap(1, c) for c in (65534, 65535, 0, 1)] == [65534, 65535, 65536, 65537]


def test_a_late_frame_from_before_the_wrap_stays_before_it() -> None:
    unwrap = CycleUnwrapper(65536)
    assert [unwrap(1, c) for c in (65535, 0, 65535, 1)] == [65535, 65536, 65535, 65537]


def test_each_key_unwraps_on_its_own() -> None:
    unwrap = CycleUnwrapper(65536)
    assert (unwrap(1, 65535), unwrap(2, 5), unwrap(1, 0), unwrap(2, 6)) == (65535, 5, 65536, 6)


def test_unwrapped_cycles_are_never_negative() -> None:
    unwrap = CycleUnwrapper(65536)
    assert [unwrap(1, c) for c in (0, 65535, 1)] == [0, 65535, 65537]
