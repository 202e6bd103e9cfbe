"""SOI_CMD intake: acceptance, every rejection reason (counted by reason), clamp and rate limit."""

from __future__ import annotations

import can
import pytest

from dbc import Codec
from emulator.ecu import EcuConfig
from emulator.frames import COMMANDED
from emulator.intake import SoiIntake

ADDRESS = 0x27
NEXT_CYCLE = {c: 5 for c in range(1, 7)}  # every cylinder's next un-latched injection is cycle 5


@pytest.fixture
def fresh_codec() -> Codec:
    return Codec()  # its own alive counters


@pytest.fixture
def intake(fresh_codec: Codec) -> SoiIntake:
    return SoiIntake(fresh_codec, EcuConfig(controller_address=ADDRESS))


def command(codec: Codec, *, cylinder: int = 1, cycle: int = 5, soi_cad: float = -8.0, **kw) -> can.Message:
    kw.setdefault("source_address", ADDRESS)
    return codec.encode(
        "SOI_CMD", {"Cylinder": cylinder, "Cycle": cycle % 65536, "SOI": soi_cad, "Mode": 1}, **kw
    )


def test_a_valid_command_for_the_next_cycle_is_accepted_and_stored(intake, fresh_codec) -> None:
    assert intake.offer(command(fresh_codec, cylinder=3, soi_cad=-7.5), NEXT_CYCLE) is None
    assert intake.accepted == 1 and intake.total_rejected == 0
    assert intake.has(3, 5)
    taken = intake.take(3, 5)
    assert taken is not None and taken.soi_cad == pytest.approx(-7.5) and taken.mode == 1
    assert not intake.has(3, 5)


def test_a_later_valid_command_for_the_same_injection_replaces_the_earlier_one(intake, fresh_codec) -> None:
    intake.offer(command(fresh_codec, soi_cad=-8.0), NEXT_CYCLE)
    intake.offer(command(fresh_codec, soi_cad=-9.0), NEXT_CYCLE)
    assert intake.take(1, 5).soi_cad == pytest.approx(-9.0)


def test_commands_up_to_the_horizon_ahead_are_accepted(intake, fresh_codec) -> None:
    horizon = intake.ecu.command_horizon_cycles
    assert intake.offer(command(fresh_codec, cycle=5 + horizon), NEXT_CYCLE) is None


def _flip_crc(msg: can.Message) -> can.Message:
    data = bytearray(msg.data)
    data[0] ^= 0xFF
    return can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=True)


def test_every_rejection_reason_is_named_and_counted_once(fresh_codec) -> None:
    """One frame per reason, each on its own intake (the E2E state is per identifier)."""
    cases = {
        "source_address": lambda c: [command(c, source_address=0x28)],
        "crc": lambda c: [_flip_crc(command(c))],
        "counter_repeat": lambda c: [command(c, counter=4), command(c, cylinder=2, counter=4)],
        "counter_jump": lambda c: [command(c, counter=0), command(c, cylinder=2, counter=5)],
        "hysteresis": lambda c: [_flip_crc(command(c)) for _ in range(3)] + [command(c)],
        "decode": lambda c: [
            can.Message(arbitration_id=command(c).arbitration_id, data=bytes(7), is_extended_id=True)
        ],
        "cylinder": lambda c: [command(c, cylinder=7, strict=False)],
        "cycle_past": lambda c: [command(c, cycle=4)],
        "cycle_ahead": lambda c: [command(c, cycle=5 + EcuConfig().command_horizon_cycles + 1)],
    }
    for reason, frames in cases.items():
        codec = Codec()
        intake = SoiIntake(codec, EcuConfig(controller_address=ADDRESS))
        verdicts = [intake.offer(msg, NEXT_CYCLE) for msg in frames(codec)]
        assert verdicts[-1] == reason, reason
        assert intake.rejections[reason] == 1, reason
    assert len(cases) == 9


def test_rejections_accumulate_per_reason(intake, fresh_codec) -> None:
    for _ in range(3):
        intake.offer(command(fresh_codec, source_address=0x30), NEXT_CYCLE)
    intake.offer(command(fresh_codec, cycle=3), NEXT_CYCLE)
    assert dict(intake.rejections) == {"source_address": 3, "cycle_past": 1}
    assert intake.total_rejected == 4 and intake.accepted == 0


def test_a_rejected_frame_is_never_stored(intake, fresh_codec) -> None:
    intake.offer(command(fresh_codec, cycle=4), NEXT_CYCLE)
    assert intake.take(1, 4) is None and intake.take(1, 5) is None


def test_the_cycle_field_wraps_at_2_16_cycles(intake, fresh_codec) -> None:
    next_cycle = {c: 65536 for c in range(1, 7)}  # the field reads 0
    assert intake.offer(command(fresh_codec, cycle=65536), next_cycle) is None
    assert intake.has(1, 65536)


def test_taking_an_injection_forgets_older_commands_of_that_cylinder(intake, fresh_codec) -> None:
    intake.offer(command(fresh_codec, cycle=5), NEXT_CYCLE)
    intake.offer(command(fresh_codec, cycle=6), NEXT_CYCLE)
    intake.offer(command(fresh_codec, cylinder=2, cycle=5), NEXT_CYCLE)
    assert intake.take(1, 6) is not None
    assert not intake.has(1, 5) and intake.has(2, 5)


def test_soi_outside_the_safe_window_is_clamped_and_counted_as_an_adjustment(intake) -> None:
    lo_cad, hi_cad = intake.ecu.soi_window_cad
    assert intake.apply_limits(lo_cad - 5.0, None) == lo_cad
    assert intake.apply_limits(hi_cad + 5.0, None) == hi_cad
    assert dict(intake.adjustments) == {"clamped": 2}
    assert intake.total_rejected == 0


def test_soi_step_larger_than_the_rate_limit_is_limited_per_cycle_and_counted(intake) -> None:
    step_cad = intake.ecu.soi_rate_cad_per_cycle
    assert intake.apply_limits(-6.0 - 2 * step_cad, -6.0) == pytest.approx(-6.0 - step_cad)
    assert intake.apply_limits(-6.0 + 0.5 * step_cad, -6.0) == pytest.approx(-6.0 + 0.5 * step_cad)
    assert dict(intake.adjustments) == {"rate_limited": 1}


def test_node_counts_rejected_commands_by_reason_and_reports_them_in_engine_status(
    make_scenario, run_engine, Commander
) -> None:
    codec = Codec()
    valid = Commander(codec)

    def responder(msg: can.Message) -> list[can.Message]:
        replies = valid(msg)
        if replies:
            signals = codec.decode(replies[0]).signals
            replies.append(command(codec, cylinder=int(signals["Cylinder"]), source_address=0x30))
        return replies

    run = run_engine(scenario=make_scenario(duration_s=1.0), responder=responder)
    rejected = run.summary["commands_rejected"]
    assert set(rejected) == {"source_address"}
    assert rejected["source_address"] == len(valid.sent)
    last_status = run.decoded("ENGINE_STATUS")[-1][1]
    assert 0 < int(last_status["RejectedCommands"]) <= rejected["source_address"]
    assert all(int(s["SoiSource"]) == COMMANDED for s in run.combustion() if s["Cycle"] >= 3)
