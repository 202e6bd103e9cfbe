"""Crank arithmetic: firing slots, engine cycles and event angles (no clock involved), with the
firing order and the exhaust valve opening taken from the engine file."""

from __future__ import annotations

import dataclasses

import pytest

from emulator import crank
from emulator.config import load_engine_file

GEOMETRY = load_engine_file()[0].geometry
LAYOUT = crank.CrankLayout.from_geometry(GEOMETRY)


def test_the_layout_is_the_engine_files_firing_order_and_evo() -> None:
    assert LAYOUT.firing_order == GEOMETRY.firing_order == (1, 5, 3, 6, 2, 4)
    assert LAYOUT.evo_cad == GEOMETRY.evo_cad


def test_slots_fire_the_cylinders_in_the_engine_files_order() -> None:
    assert [LAYOUT.cylinder(slot) for slot in range(12)] == [1, 5, 3, 6, 2, 4, 1, 5, 3, 6, 2, 4]


def test_another_firing_order_in_the_engine_file_changes_the_slots() -> None:
    layout = crank.CrankLayout.from_geometry(dataclasses.replace(GEOMETRY, firing_order=(1, 4, 2, 6, 3, 5)))
    assert [layout.cylinder(slot) for slot in range(6)] == [1, 4, 2, 6, 3, 5]


def test_the_engine_cycle_advances_every_six_slots_starting_at_1() -> None:
    assert [LAYOUT.cycle(slot) for slot in range(13)] == [1] * 6 + [2] * 6 + [3]


def test_tdcs_are_120_cad_apart_and_a_cycle_is_720_cad() -> None:
    assert LAYOUT.tdc_angle(1) - LAYOUT.tdc_angle(0) == pytest.approx(120.0)
    assert LAYOUT.tdc_angle(6) - LAYOUT.tdc_angle(0) == pytest.approx(crank.CYCLE_CAD)


def test_each_slot_latches_before_tdc_and_reports_at_evo(latch_advance_cad: float = 25.0) -> None:
    latch, tdc, report = LAYOUT.events_for_slot(4, latch_advance_cad)
    assert (latch.kind, tdc.kind, report.kind) == (crank.Kind.LATCH, crank.Kind.TDC, crank.Kind.REPORT)
    assert {(e.cylinder, e.cycle) for e in (latch, tdc, report)} == {(2, 1)}
    assert tdc.angle_cad - latch.angle_cad == pytest.approx(latch_advance_cad)
    assert report.angle_cad - tdc.angle_cad == pytest.approx(GEOMETRY.evo_cad)


def test_schedule_yields_events_in_angle_order_and_every_slot_exactly_three_times() -> None:
    schedule = crank.CrankSchedule(25.0, LAYOUT)
    events = [schedule.pop() for _ in range(3 * 60)]
    angles = [e.angle_cad for e in events]
    assert angles == sorted(angles)
    tdc_slots = [e.slot for e in events if e.kind is crank.Kind.TDC]
    assert tdc_slots == list(range(len(tdc_slots)))


def test_a_slots_latch_comes_after_the_previous_slots_tdc() -> None:
    schedule = crank.CrankSchedule(25.0, LAYOUT)
    events = [schedule.pop() for _ in range(60)]
    for slot in range(1, 10):
        order = [(e.kind, e.slot) for e in events]
        assert order.index((crank.Kind.TDC, slot - 1)) < order.index((crank.Kind.LATCH, slot))


def test_the_report_of_a_slot_precedes_the_latch_of_the_same_cylinder_one_cycle_later() -> None:
    schedule = crank.CrankSchedule(25.0, LAYOUT)
    events = [(e.kind, e.slot) for e in (schedule.pop() for _ in range(90))]
    for slot in range(12):
        assert events.index((crank.Kind.REPORT, slot)) < events.index((crank.Kind.LATCH, slot + 6))


@pytest.mark.parametrize("latch_advance_cad", [0.0, -5.0, 120.0, 150.0])
def test_latch_advance_outside_0_to_120_cad_is_refused(latch_advance_cad: float) -> None:
    with pytest.raises(ValueError, match="latch_advance_cad"):
        crank.CrankSchedule(latch_advance_cad, LAYOUT)
