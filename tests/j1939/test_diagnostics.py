"""Diagnostics (J1939-73): DM1 once a second, lamps, DTC layout, occurrences, DM2, DM3, DM11."""

from __future__ import annotations

import pytest

from dbc import Codec
from j1939 import Diagnostics, J1939Services, load_dtc_table
from j1939.dtc import DtcTableError, default_path

from .conftest import named, request, settle

TABLE = load_dtc_table()


def dm(codec: Codec, services: J1939Services, frames) -> list:
    assert services.diagnostics is not None
    return [services.diagnostics.decode(bytes(m.data)) for m in named(codec, frames, "DM1")]


def test_dm1_without_an_active_dtc_is_the_no_dtc_frame(codec: Codec, engine_services) -> None:
    [frame] = named(codec, settle(engine_services), "DM1")
    assert (frame.arbitration_id, bytes(frame.data)) == (0x18FECA00, bytes([0, 0xFF, 0, 0, 0, 0, 0xFF, 0xFF]))


def test_dm1_goes_out_once_a_second(codec: Codec, engine_services) -> None:
    frames = settle(engine_services)
    for step in range(1, 301):
        frames += engine_services.poll(0.25 + 0.01 * step)
    assert [round(m.timestamp, 2) for m in named(codec, frames, "DM1")] == [0.25, 1.25, 2.25, 3.25]


def test_one_dtc_fits_one_dm1_frame_with_the_j1939_73_layout(codec: Codec, engine_services) -> None:
    settle(engine_services)
    engine_services.diagnostics.set(TABLE.engine.misfire, True, 0.5, cylinder=3)  # SPN 1325, FMI 31, MIL
    [frame] = named(codec, engine_services.poll(1.25), "DM1")
    spn = 1325
    assert bytes(frame.data) == bytes([0b01000000, 0xFF, spn & 0xFF, spn >> 8, ((spn >> 16) << 5) | 31, 1,
                                       0xFF, 0xFF])  # fmt: skip


def test_a_19_bit_spn_puts_its_top_bits_in_byte_4(codec: Codec) -> None:
    diag = Diagnostics(codec)
    diag.set(TABLE.engine.soi_cmd_e2e, True, 0.0)  # SPN 516180 = 0x7E054
    payload = diag.payload(diag.active())
    assert payload[2:5] == bytes([0x54, 0xE0, (0x7 << 5) | 19])


def test_an_event_dtc_stays_active_for_its_hold_time(codec: Codec) -> None:
    diag = Diagnostics(codec)
    diag.event(TABLE.engine.soi_cmd_e2e, 10.0)
    diag.expire(11.9)
    assert len(diag.active()) == 1
    diag.expire(12.0)
    assert diag.active() == [] and len(diag.previously_active()) == 1


def test_each_activation_counts_one_occurrence(codec: Codec) -> None:
    diag = Diagnostics(codec)
    for now in (0.0, 2.0, 4.0):
        diag.set(TABLE.engine.base_map, True, now, cylinder=1)
        diag.set(TABLE.engine.base_map, False, now + 1, cylinder=1)
    diag.set(TABLE.engine.base_map, True, 6.0, cylinder=1)
    [dtc] = diag.active()
    assert (dtc.spn, dtc.fmi, dtc.occurrences) == (516170, 31, 4)


def test_dm2_on_request_lists_the_previously_active_dtcs(codec: Codec, engine_services) -> None:
    settle(engine_services)
    diag = engine_services.diagnostics
    diag.set(TABLE.engine.base_map, True, 0.3, cylinder=2)
    diag.set(TABLE.engine.base_map, False, 0.4, cylinder=2)
    engine_services.on_frame(request(65227, 0xF9, 0x00))
    [dm2] = named(codec, engine_services.poll(0.5), "DM2")
    assert diag.decode(bytes(dm2.data))[1] == [(516171, 31, 1)]


def test_dm11_clears_the_active_dtcs_with_a_positive_ack(codec: Codec, engine_services) -> None:
    settle(engine_services)
    engine_services.diagnostics.set(TABLE.engine.base_map, True, 0.3, cylinder=2)
    engine_services.on_frame(request(65235, 0xF9, 0x00))
    [ack] = named(codec, engine_services.poll(0.5), "ACKNOWLEDGEMENT")
    assert codec.decode(ack).signals["ControlByte"] == 0 and engine_services.diagnostics.active() == []


def test_dm3_forgets_the_previously_active_dtcs(codec: Codec, engine_services) -> None:
    settle(engine_services)
    diag = engine_services.diagnostics
    diag.set(TABLE.engine.base_map, True, 0.3, cylinder=2)
    diag.set(TABLE.engine.base_map, False, 0.4, cylinder=2)
    engine_services.on_frame(request(65228))  # global: cleared, not acknowledged
    assert named(codec, engine_services.poll(0.5), "ACKNOWLEDGEMENT") == []
    assert diag.previously_active() == []


def test_two_dtcs_go_out_with_bam_and_light_both_lamps(codec: Codec, engine_services) -> None:
    settle(engine_services)
    engine_services.diagnostics.set(TABLE.engine.misfire, True, 0.5, cylinder=1)
    engine_services.diagnostics.set(TABLE.engine.base_map, True, 0.5, cylinder=6)
    frames = engine_services.poll(1.25)
    [cm] = named(codec, frames, "TP_CM")
    signals = codec.decode(cm).signals
    assert (signals["ControlByte"], signals["TotalMessageSize"], signals["TotalPackets"]) == (32, 10, 2)
    assert signals["PacketedPGN"] == 65226 and named(codec, frames, "DM1") == []


def test_the_dtc_table_names_the_file_and_key_of_a_bad_entry(tmp_path) -> None:
    bad = tmp_path / "dtc.yaml"
    bad.write_text(default_path().read_text().replace("fmi: 31, lamp: mil", "fmi: 32, lamp: mil"))
    with pytest.raises(DtcTableError, match=r"dtc.yaml: engine.misfire.fmi: expected 0..31, got 32"):
        load_dtc_table(bad)


def test_two_entries_may_not_share_a_dtc(tmp_path) -> None:
    bad = tmp_path / "dtc.yaml"
    bad.write_text(default_path().read_text().replace("spn: 516200", "spn: 516160"))  # FMI 9 too
    match = "controller.sensors_stale: expected a DTC of its own, got engine.soi_cmd_timeout's"
    with pytest.raises(DtcTableError, match=match):
        load_dtc_table(bad)
