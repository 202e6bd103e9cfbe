"""The DBC is the bus contract: messages, J1939 layouts, cycle times, and what cantools makes of it."""

from __future__ import annotations

import subprocess
import sys

import cantools
import pytest

from dbc import Codec

REQUIRED = {
    "EEC1": "ENGINE",
    "IC1": "ENGINE",
    "AT1IG1": "ENGINE",
    "EGF1": "ENGINE",
    "LFE1": "ENGINE",
    "EI": "ENGINE",
    "AIRPATH": "ENGINE",
    "COMBUSTION": "ENGINE",
    "SOI_CMD": "CONTROLLER",
    "CTRL_STATUS": "CONTROLLER",
    "BENCH_CMD": "BENCH",
    "SIM_TRUTH": "ENGINE",
}


def test_cantools_dump_lists_every_required_message(codec: Codec) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "dump", str(codec.path)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    for name in REQUIRED:
        assert f"Name:           {name}\n" in out


@pytest.mark.parametrize("name, sender", sorted(REQUIRED.items()))
def test_message_is_j1939_and_sent_by_its_node(codec: Codec, name: str, sender: str) -> None:
    message = codec.database.get_message_by_name(name)
    assert message.protocol == "j1939"
    assert message.senders == [sender]
    assert message.length == 8


def test_node_addresses_are_engine_0_bench_f9(codec: Codec) -> None:
    assert codec.node_addresses["ENGINE"] == 0x00
    assert codec.node_addresses["BENCH"] == 0xF9
    assert codec.node_addresses["CONTROLLER"] == 0x27


@pytest.mark.parametrize(
    "name, pgn, priority",
    [
        ("EEC1", 61444, 3),
        ("IC1", 65270, 6),
        ("AT1IG1", 61454, 6),
        ("EGF1", 61450, 6),
        ("LFE1", 65266, 6),
        ("EI", 65170, 6),
        ("SOI_CMD", 0xEF00, 3),
    ],
)
def test_standard_and_proprietary_a_pgns(codec: Codec, name: str, pgn: int, priority: int) -> None:
    spec = codec.spec(name)
    assert spec.pgn == pgn
    assert (spec.frame_id >> 26) & 7 == priority


def test_soi_cmd_is_addressed_to_the_engine(codec: Codec) -> None:
    assert (codec.spec("SOI_CMD").frame_id >> 8) & 0xFF == 0x00


@pytest.mark.parametrize(
    "name",
    ["AIRPATH", "COMBUSTION", "COMBUSTION_DETAIL", "SIM_TRUTH", "ENGINE_STATUS", "CTRL_STATUS", "BENCH_CMD"],
)
def test_proprietary_broadcasts_use_proprietary_b(codec: Codec, name: str) -> None:
    assert 0xFF00 <= codec.spec(name).pgn <= 0xFFFF


def test_eec1_engine_speed_reads_700_rpm_from_bytes_e0_15(codec: Codec) -> None:
    import can

    frame = can.Message(
        arbitration_id=0x0CF00400, data=bytes([0xFF, 0xFF, 0xFF, 0xE0, 0x15, 0xFF, 0xFF, 0xFF])
    )
    assert codec.decode(frame).signals["EngineSpeed"] == 700.0


@pytest.mark.parametrize(
    "message, signal, spn_start, spn_length, scale, offset",
    [
        ("EEC1", "EngineSpeed", 24, 16, 0.125, 0),
        ("IC1", "EngIntakeManifold1Press", 8, 8, 2, 0),
        ("IC1", "EngIntakeManifold1Temp", 16, 8, 1, -40),
        ("AT1IG1", "Aftrtrtmnt1IntakePercentOxygen", 16, 16, 0.000514, -12),
        ("EGF1", "EngEGR1MassFlowRate", 0, 16, 0.05, 0),
        ("EGF1", "EngIntakeAirMassFlowRate", 16, 16, 0.05, 0),
        ("LFE1", "EngFuelRate", 0, 16, 0.05, 0),
        ("EI", "EngExhaustGasPress", 8, 16, 0.0078125, -250),
    ],
)
def test_standard_signals_use_the_sae_layout(
    codec: Codec, message: str, signal: str, spn_start: int, spn_length: int, scale: float, offset: float
) -> None:
    sig = codec.database.get_message_by_name(message).get_signal_by_name(signal)
    assert (sig.start, sig.length, sig.byte_order, sig.is_signed) == (
        spn_start,
        spn_length,
        "little_endian",
        False,
    )
    assert sig.scale == pytest.approx(scale) and sig.offset == pytest.approx(offset)


def test_cyclic_messages_carry_gen_msg_cycle_time(codec: Codec) -> None:
    cyclic = {n: s.cycle_time_s for n, s in codec.specs.items() if s.cycle_time_s}
    assert set(cyclic) == {
        "EEC1", "IC1", "AT1IG1", "EGF1", "LFE1", "EI", "AIRPATH", "ENGINE_STATUS", "BENCH_CMD"
    }  # fmt: skip
    assert cyclic["EEC1"] == 0.020 and cyclic["IC1"] == 0.5


@pytest.mark.parametrize("name", ["COMBUSTION", "COMBUSTION_DETAIL", "SOI_CMD", "CTRL_STATUS", "SIM_TRUTH"])
def test_per_event_frames_say_so(codec: Codec, name: str) -> None:
    message = codec.database.get_message_by_name(name)
    assert message.cycle_time is None
    assert "no cycle time" in message.comment.lower() or "with each" in message.comment.lower()


@pytest.mark.parametrize(
    "message, signal, resolution",
    [
        ("AIRPATH", "IntakeManifoldPressure", 0.1),
        ("AIRPATH", "IntakeManifoldTemp", 0.1),
        ("COMBUSTION", "CA50", 0.01),
        ("COMBUSTION", "SOI", 0.01),
        ("SOI_CMD", "SOI", 0.01),
    ],
)
def test_control_signals_meet_required_resolution(
    codec: Codec, message: str, signal: str, resolution: float
) -> None:
    assert codec.database.get_message_by_name(message).get_signal_by_name(signal).scale <= resolution


def test_ca50_range_covers_minus_30_to_60_cad(codec: Codec) -> None:
    sig = codec.database.get_message_by_name("COMBUSTION").get_signal_by_name("CA50")
    assert sig.minimum <= -30 and sig.maximum >= 60


def test_cantools_decode_cli_decodes_a_candump_line(codec: Codec) -> None:
    line = "(1.000000) vcan0 0CF00400#FFFFFFE015FFFFFF\n"
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(codec.path)],
        input=line,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "EngineSpeed: 700.0 rpm" in out


def test_every_dbc_loads_strictly(codec: Codec) -> None:
    cantools.database.load_file(str(codec.path), strict=True)


def test_the_controllers_mode_enum_is_the_dbcs_value_table(codec: Codec) -> None:
    from controller.supervisor import Mode

    table = {v: k for k, v in codec.choices("SOI_CMD", "Mode").items()}
    assert {m.name: int(m) for m in Mode} == {
        "NONE": table["None"],
        "ADAPTIVE": table["Adaptive"],
        "FEEDFORWARD": table["Feedforward"],
        "PID": table["PID"],
        "FF_FALLBACK": table["FeedforwardFallback"],
        "HOLD": table["Hold"],
        "HYBRID": table["Hybrid"],
    }
    assert codec.choices("CTRL_STATUS", "Mode") == codec.choices("SOI_CMD", "Mode")


def test_the_engines_soi_source_constants_are_the_dbcs_value_table(codec: Codec) -> None:
    from emulator import frames

    table = {v: k for k, v in codec.choices("COMBUSTION", "SoiSource").items()}
    assert (frames.COMMANDED, frames.BASE_MAP_TIMEOUT, frames.HELD_LAST_VALID) == (
        table["Commanded"], table["BaseMapTimeout"], table["HeldLastValid"],
    )  # fmt: skip
    assert (frames.UNFUELLED, frames.BASE_MAP_STARTUP, frames.OVERRIDE) == (
        table["Unfuelled"], table["BaseMapStartup"], table["Override"],
    )  # fmt: skip


def test_sim_truth_page1_carries_physical_truth_only(codec: Codec) -> None:
    """True SOC and CA50 as burned, the charge's phi and the true speed: no control-model states (the
    bench forms x1, x2 in its controller model's coordinates)."""
    signals = codec.database.get_message_by_name("SIM_TRUTH").signals
    page1 = {s.name: s for s in signals if s.multiplexer_ids == [1]}
    assert set(page1) == {"SOC", "CA50", "EquivalenceRatio", "EngineSpeed"}
    assert not {"X1", "X2"} & {s.name for s in signals}
    for name in ("SOC", "CA50"):  # the analyser's resolution, the range of COMBUSTION.CA50 (no value = max)
        sig = page1[name]
        assert sig.scale == 0.01 and sig.minimum <= -30 and sig.maximum >= 60 and sig.unit == "deg"
    phi, speed = page1["EquivalenceRatio"], page1["EngineSpeed"]
    assert phi.scale <= 0.0005 and phi.minimum == 0 and phi.maximum >= 1.5  # a rich cylinder still fits
    assert speed.scale <= 0.5 and speed.maximum >= 2000  # the plant's whole 500..2000 rpm envelope
    bits = sorted((s.start, s.start + s.length) for s in page1.values())  # after Page and Cylinder
    assert bits[0][0] >= 8 and bits[-1][1] <= 64
    assert all(a[1] <= b[0] for a, b in zip(bits, bits[1:], strict=False))  # no overlaps


def test_sim_truth_page1_round_trips_an_event(codec: Codec) -> None:
    values = {"Page": 1, "Cylinder": 4, "SOC": -1.37, "CA50": 8.21, "EquivalenceRatio": 0.7123,
              "EngineSpeed": 1437.5}  # fmt: skip
    decoded = codec.decode(codec.encode("SIM_TRUTH", values)).signals
    assert decoded["SOC"] == pytest.approx(-1.37, abs=1e-9)
    assert decoded["CA50"] == pytest.approx(8.21, abs=1e-9)
    assert decoded["EquivalenceRatio"] == pytest.approx(0.7123, abs=2.5e-4)
    assert decoded["EngineSpeed"] == 1437.5
