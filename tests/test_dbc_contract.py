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


#: Every SAE message of the DBC: its PGN and its default priority in the public J1939 definitions
#: (so that tools matching the identifier without the source address see it).
STANDARD = [
    ("EEC1", 61444, 3, 0x0CF00400),
    ("IC1", 65270, 6, 0x18FEF600),
    ("AT1IG1", 61454, 6, 0x18F00E00),
    ("EGF1", 61450, 3, 0x0CF00A00),
    ("LFE1", 65266, 6, 0x18FEF200),
    ("EI", 65170, 6, 0x18FE9200),
    ("ADDRESS_CLAIMED", 60928, 6, 0x18EEFF00),
    ("REQUEST", 59904, 6, 0x18EAFF00),
    ("ACKNOWLEDGEMENT", 59392, 6, 0x18E8FF00),
    ("TP_CM", 60416, 7, 0x1CECFF00),
    ("TP_DT", 60160, 7, 0x1CEBFF00),
    ("DM1", 65226, 6, 0x18FECA00),
    ("DM2", 65227, 6, 0x18FECB00),
    ("DM3", 65228, 6, 0x18FECC00),
    ("DM11", 65235, 6, 0x18FED300),
    ("COMPONENT_ID", 65259, 6, 0x18FEEB00),
    ("SOFTWARE_ID", 65242, 6, 0x18FEDA00),
    ("HOURS", 65253, 6, 0x18FEE500),
]


@pytest.mark.parametrize("name, pgn, priority, frame_id", STANDARD)
def test_standard_messages_have_their_pgn_and_default_priority(
    codec: Codec, name: str, pgn: int, priority: int, frame_id: int
) -> None:
    spec = codec.spec(name)
    assert (spec.pgn, (spec.frame_id >> 26) & 7, spec.frame_id) == (pgn, priority, frame_id)


def test_every_standard_message_of_the_dbc_is_checked(codec: Codec) -> None:
    standard = {n for n, s in codec.specs.items() if not (0xEF00 <= s.pgn <= 0xEFFF or s.pgn >= 0xFF00)}
    assert standard == {name for name, *_ in STANDARD}


def test_soi_cmd_is_proprietary_a_at_priority_3(codec: Codec) -> None:
    spec = codec.spec("SOI_CMD")
    assert (spec.pgn, (spec.frame_id >> 26) & 7) == (0xEF00, 3)


@pytest.mark.parametrize("name", ["REQUEST", "ACKNOWLEDGEMENT", "TP_CM", "TP_DT", "ADDRESS_CLAIMED"])
def test_pdu1_service_messages_are_matched_for_every_destination(codec: Codec, name: str) -> None:
    frame_id = codec.spec(name).frame_id
    assert (frame_id >> 8) & 0xFF == 0xFF  # the DBC's default: to global
    assert codec.name_of((frame_id & ~0xFF00) | 0x2700) == name


#: J1939-71 codes of the standard signals: 1 byte error 0xFE / not available 0xFF, 2 bytes
#: 0xFE00 / 0xFFFF, 4 bytes 0xFE000000 / 0xFFFFFFFF; the DBC maximum is the top valid value.
_CODES = {4: (14, 15), 8: (0xFE, 0xFF), 16: (0xFE00, 0xFFFF), 32: (0xFE000000, 0xFFFFFFFF)}
_TOP_VALID = {4: 13, 8: 0xFA, 16: 0xFAFF, 32: 0xFAFFFFFF}
MEASURED_STANDARD = [
    (m, s) for m in ("EEC1", "IC1", "AT1IG1", "EGF1", "LFE1", "HOURS")
    for s in Codec.default().spec(m).signal_names
    if s not in ("SrcAddrssOfCtrllngDvcFrEngCtrl", "EngineTorqueMode")  # an address, a state
]  # fmt: skip


@pytest.mark.parametrize("message, signal", MEASURED_STANDARD)
def test_standard_signals_name_the_j1939_error_and_not_available_codes(
    codec: Codec, message: str, signal: str
) -> None:
    sig = codec.database.get_message_by_name(message).get_signal_by_name(signal)
    error, not_available = _CODES[sig.length]
    assert codec.choices(message, signal) == {error: "Error", not_available: "NotAvailable"}
    top = _TOP_VALID[sig.length] * sig.scale + sig.offset
    assert sig.maximum <= top + 1e-9 * abs(top)  # the range never reaches a code


@pytest.mark.parametrize(
    "message, signal", [("COMBUSTION", "CA50"), ("SIM_TRUTH", "SOC"), ("SIM_TRUTH", "CA50")]
)
def test_proprietary_no_value_codes_are_value_tables(codec: Codec, message: str, signal: str) -> None:
    assert codec.choices(message, signal) == {0xFFFF: "NoValue"}


def test_nox_is_sent_as_not_available_0xffff(codec: Codec) -> None:
    from emulator.frames import FrameBuilder

    values = FrameBuilder(codec).cyclic("AT1IG1", _sensors(), {})
    frame = codec.encode("AT1IG1", values)
    assert frame.data[0:2] == b"\xff\xff"
    decoded = cantools.database.load_file(str(codec.path)).decode_message(frame.arbitration_id, frame.data)
    assert decoded["Aftertreatment1IntakeNOx"] == "NotAvailable"


def _sensors():
    from emulator.plant import Sensors

    return Sensors(**{f: 0.1 for f in Sensors.__dataclass_fields__})


@pytest.mark.parametrize(
    "message, signal, spn",
    [("EEC1", "EngineSpeed", 190), ("IC1", "EngIntakeManifold1Press", 102),
     ("EGF1", "EngEGR1MassFlowRate", 2659), ("AT1IG1", "Aftertreatment1IntakeNOx", 3216),
     ("AIRPATH", "IntakeO2Fraction", 516098)],
)  # fmt: skip
def test_measured_signals_carry_their_spn(codec: Codec, message: str, signal: str, spn: int) -> None:
    sig = codec.database.get_message_by_name(message).get_signal_by_name(signal)
    assert sig.dbc.attributes["SPN"].value == spn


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
    engine = {"EEC1", "IC1", "AT1IG1", "EGF1", "LFE1", "EI", "AIRPATH", "ENGINE_STATUS"}
    assert set(cyclic) == engine | {"BENCH_CMD", "DM1"}
    assert cyclic["DM1"] == 1.0  # J1939-73: once a second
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


@pytest.mark.parametrize("speed_rpm", [500.0, 1200.5, 2100.0])
def test_sim_truth_engine_speed_is_exact_over_the_speed_envelope(codec: Codec, speed_rpm: float) -> None:
    values = {
        "Page": 1,
        "Cylinder": 1,
        "SOC": 0.0,
        "CA50": 8.0,
        "EquivalenceRatio": 0.7,
        "EngineSpeed": speed_rpm,
    }
    assert codec.decode(codec.encode("SIM_TRUTH", values)).signals["EngineSpeed"] == speed_rpm
