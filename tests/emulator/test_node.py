"""EngineNode on an in-memory bus: frame periods, COMBUSTION sequencing, fallback and recovery.

Simulated time is the log's timestamp; no wall clock is involved (fake clock, fake bus).
"""

from __future__ import annotations

import dataclasses

import pytest

from emulator.config import load_engine_file
from emulator.ecu import EcuConfig
from emulator.frames import (
    BASE_MAP_STARTUP,
    BASE_MAP_TIMEOUT,
    COMMANDED,
    CYCLIC_MESSAGES,
    HELD_LAST_VALID,
    UNFUELLED,
)
from emulator.node import SimMode

FIRING_ORDER = load_engine_file()[0].geometry.firing_order  #: the shipped engine file's

DURATION_10_S = 10.0


def test_every_cyclic_message_keeps_its_dbc_cycle_time_in_simulated_time_without_drift_over_10_s(
    make_scenario, run_engine, codec
) -> None:
    run = run_engine(scenario=make_scenario(duration_s=DURATION_10_S))
    for name in CYCLIC_MESSAGES:
        period_s = codec.spec(name).cycle_time_s
        assert period_s, name
        stamps = [t for t, _ in run.decoded(name)]
        first = stamps[0]
        assert 0.0 <= first < period_s, name
        assert len(stamps) == int((DURATION_10_S - first) / period_s + 1e-9) + 1, name
        worst_error_s = max(abs(t - (first + i * period_s)) for i, t in enumerate(stamps))
        assert worst_error_s < 1e-6, f"{name}: drift {worst_error_s * 1e3:.6f} ms"


def test_cyclic_messages_are_staggered_so_no_two_start_at_the_same_instant(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=0.6))
    firsts = [run.decoded(name)[0][0] for name in CYCLIC_MESSAGES]
    assert len(set(firsts)) == len(firsts)


def test_combustion_reports_one_frame_per_cylinder_per_cycle_in_firing_order_1_5_3_6_2_4(
    make_scenario, run_engine
) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.0))
    rows = run.combustion()
    assert len(rows) >= 6 * 8
    cylinders = [int(s["Cylinder"]) for s in rows]
    assert cylinders == [FIRING_ORDER[i % 6] for i in range(len(rows))]
    cycles = [int(s["Cycle"]) for s in rows]
    assert cycles == [i // 6 + 1 for i in range(len(rows))]


def test_the_firing_order_is_the_engine_files(make_scenario, run_engine) -> None:
    shipped, _ = load_engine_file()
    geometry = dataclasses.replace(shipped.geometry, firing_order=(1, 4, 2, 6, 3, 5))
    plant = dataclasses.replace(shipped, geometry=geometry)
    rows = run_engine(scenario=make_scenario(duration_s=0.5), plant=plant).combustion()
    assert [int(s["Cylinder"]) for s in rows[:12]] == [1, 4, 2, 6, 3, 5] * 2


def test_each_cylinders_cycle_field_increments_by_one_per_engine_cycle(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.0))
    for cylinder in FIRING_ORDER:
        cycles = [int(s["Cycle"]) for s in run.combustion(cylinder)]
        assert cycles == list(range(1, len(cycles) + 1))


@pytest.mark.parametrize("speed_rpm", [1200.0, 1500.0])
def test_combustion_frames_are_120_cad_apart_in_simulated_time(
    make_scenario, run_engine, speed_rpm: float
) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.0, speed_rpm=speed_rpm))
    stamps = [t for t, _ in run.decoded("COMBUSTION")]
    slot_s = 120.0 / (6.0 * speed_rpm)  # 16.67 ms at 1200 rpm
    gaps_s = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert gaps_s == pytest.approx([slot_s] * len(gaps_s), abs=1e-9)
    if speed_rpm == 1200.0:
        assert slot_s == pytest.approx(0.016667, abs=1e-6)


def test_cycle_1_is_unfuelled_with_no_valid_ca50(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=0.5))
    first = [s for s in run.combustion() if int(s["Cycle"]) == 1]
    assert len(first) == 6
    assert all(int(s["CA50Valid"]) == 0 and int(s["SoiSource"]) == UNFUELLED for s in first)


def test_cycle_2_runs_the_base_map(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=0.5))
    second = [s for s in run.combustion() if int(s["Cycle"]) == 2]
    assert len(second) == 6
    assert all(int(s["SoiSource"]) == BASE_MAP_STARTUP and int(s["CA50Valid"]) == 1 for s in second)


def test_valid_commands_are_applied_from_cycle_3_on_as_commanded_soi(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.0), commander_soi=lambda c, k: -8.0)
    later = [s for s in run.combustion() if int(s["Cycle"]) >= 3]
    assert len(later) >= 6 * 5
    assert all(int(s["SoiSource"]) == COMMANDED for s in later)
    assert [s["SOI"] for s in later] == pytest.approx([-8.0] * len(later), abs=0.01)
    assert run.summary["commands_rejected"] == {} and run.summary["missed_commands"] == {}


def test_without_any_controller_cylinders_fall_back_to_the_base_map(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.0), commander_soi=lambda c, k: None)
    later = [s for s in run.combustion() if int(s["Cycle"]) >= 3]
    assert all(int(s["SoiSource"]) == BASE_MAP_TIMEOUT for s in later)
    assert run.summary["base_map_cylinders"] == [1, 2, 3, 4, 5, 6]


def test_commanded_soi_outside_the_safe_window_is_clamped_then_rate_limited_and_both_counted(
    make_scenario,
    run_engine,
) -> None:
    ecu = dataclasses.replace(EcuConfig(), soi_window_cad=(-20.0, 5.0), soi_rate_cad_per_cycle=5.0)
    run = run_engine(scenario=make_scenario(duration_s=1.0), ecu=ecu, commander_soi=lambda c, k: -25.0)
    soi_by_cycle = [s["SOI"] for s in run.combustion(1)][:6]
    # base -6 in cycles 1-2, then at most 5 CAD per cycle towards the clamped -20
    assert soi_by_cycle == pytest.approx([-6.0, -6.0, -11.0, -16.0, -20.0, -20.0], abs=0.01)
    adjustments = run.summary["command_adjustments"]
    commanded = [s for s in run.combustion() if int(s["SoiSource"]) == COMMANDED]
    # every applied command was clamped (accepted ones for cycles past the end are never applied)
    assert len(commanded) <= adjustments["clamped"] <= run.summary["commands_accepted"]
    assert adjustments["rate_limited"] == 6 * 2  # cycles 3 and 4 of every cylinder


def _skip_cylinder(cylinder: int, cycles: range):
    return lambda c, k: None if (c == cylinder and k in cycles) else -8.0


def test_a_single_missed_command_holds_the_last_valid_soi(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.0), commander_soi=_skip_cylinder(5, range(5, 6)))
    sources = {int(s["Cycle"]): int(s["SoiSource"]) for s in run.combustion(5)}
    assert sources[4] == COMMANDED
    assert sources[5] == HELD_LAST_VALID
    assert sources[6] == COMMANDED
    assert run.summary["missed_commands"] == {"5": 1}


def test_no_valid_command_for_cmd_timeout_cycles_falls_back_to_the_base_map_then_recovers(
    make_scenario, run_engine, codec
) -> None:
    ecu = EcuConfig()
    missing = range(5, 5 + ecu.cmd_timeout_cycles + 3)
    run = run_engine(
        scenario=make_scenario(duration_s=2.0), ecu=ecu, commander_soi=_skip_cylinder(3, missing)
    )
    sources = {int(s["Cycle"]): int(s["SoiSource"]) for s in run.combustion(3)}
    for k in missing:
        misses_in_row = k - missing.start + 1
        expected = BASE_MAP_TIMEOUT if misses_in_row >= ecu.cmd_timeout_cycles else HELD_LAST_VALID
        assert sources[k] == expected, f"cycle {k}"
    assert sources[missing.stop] == COMMANDED  # recovery with the first valid command
    masks = [(t, int(s["BaseMapFallbackMask"])) for t, s in run.decoded("ENGINE_STATUS")]
    assert any(mask == 1 << (3 - 1) for _, mask in masks), "cylinder 3's bit never set"
    assert masks[-1][1] == 0, "bit not cleared after recovery"
    assert run.summary["base_map_cylinders"] == []


def test_other_cylinders_stay_commanded_while_one_cylinder_is_on_the_base_map(
    make_scenario, run_engine
) -> None:
    run = run_engine(scenario=make_scenario(duration_s=1.5), commander_soi=_skip_cylinder(3, range(5, 12)))
    for cylinder in (1, 5, 6, 2, 4):
        assert all(int(s["SoiSource"]) == COMMANDED for s in run.combustion(cylinder) if s["Cycle"] >= 3)


def test_realtime_mode_on_a_fake_clock_sends_the_same_frames_at_the_same_simulated_times_as_lockstep(
    make_scenario, run_engine
) -> None:
    scenario = make_scenario(duration_s=0.5)
    lockstep = run_engine(scenario=scenario, mode=SimMode.LOCKSTEP)
    realtime = run_engine(scenario=scenario, mode=SimMode.REALTIME)

    def frames(run):  # ENGINE_STATUS differs by design: it reports the mode
        return [
            (m.timestamp, m.arbitration_id, bytes(m.data))
            for m in run.log
            if not m.is_rx and run.codec.name_of(m.arbitration_id) != "ENGINE_STATUS"
        ]

    assert frames(realtime) == frames(lockstep)
    assert realtime.summary["lateness_ms"]["cyclic"]["max"] < 50.0  # fake clock: waits end on time


def test_engine_status_reports_the_simulation_mode_and_running_state(make_scenario, run_engine) -> None:
    run = run_engine(scenario=make_scenario(duration_s=0.5), mode=SimMode.LOCKSTEP)
    status = [s for _, s in run.decoded("ENGINE_STATUS")]
    assert all(int(s["SimMode"]) == int(SimMode.LOCKSTEP) for s in status)
    assert int(status[-1]["RunState"]) == 1


def test_in_lockstep_a_controller_that_goes_silent_costs_one_full_wait_not_one_per_cylinder(
    run_engine, Commander, make_scenario
) -> None:
    from dbc import Codec
    from emulator.node import SILENT_WAIT_S

    codec = Codec()
    commander = Commander(codec, lambda cylinder, cycle: -5.0 if cycle <= 5 else None)
    run = run_engine(scenario=make_scenario(2.0), responder=commander)
    full = run.node.ecu.lockstep_wait_s
    misses_to_base_map = 6 * run.node.ecu.cmd_timeout_cycles
    assert run.summary["base_map_cylinders"] == [1, 2, 3, 4, 5, 6]
    assert run.summary["lockstep_wait_s"] == pytest.approx(
        full + (misses_to_base_map - 1) * SILENT_WAIT_S, rel=0.05
    )


def test_the_ei_frame_carries_the_lagged_exhaust_pressure_as_spn_1209_gauge(codec) -> None:
    from emulator.frames import FrameBuilder
    from emulator.plant import Engine, Targets, load_engine_config

    engine = Engine(load_engine_config())
    engine.set_targets(Targets(speed_rpm=1200, boost_bar=2.0, phi=0.7, egr=0.25))
    for cylinder in range(1, 7):
        engine.combust(cylinder, -5.0, True)
    engine.advance(3.0)
    sensors = engine.sensors()
    values = FrameBuilder(codec).cyclic("EI", sensors, {})
    decoded = codec.decode(codec.encode("EI", values)).signals
    gauge_kpa = sensors.p_em_sensor_kpa - 101.1  # SPN 106 air inlet pressure of IC1
    assert decoded["EngExhaustGasPress"] == pytest.approx(gauge_kpa, abs=0.0078125)
    assert 0.0 < gauge_kpa < codec.maximum("EI", "EngExhaustGasPress")
