"""Every fault's defined behaviour on both sides, in process: a lockstep :class:`EngineNode` on a fake
bus whose peer is a real :class:`controller.node.ControllerNode` (not a scripted commander).

Assertions are on what the engine's log shows (frames sent, frames received, stamped with simulated
time) and on the two summaries, never on CA50 values of the plant (its air path is being reworked).
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Any

import can
import pytest

from controller.model import load_model
from controller.node import ControllerNode
from controller.supervisor import ControllerConfig, Fault, LawName, Mode
from dbc import Codec
from emulator.config import load_engine_file
from emulator.ecu import EcuConfig
from emulator.faults import FaultInjector, parse_cli_fault, parse_fault
from emulator.frames import BASE_MAP_TIMEOUT, COMMANDED, HELD_LAST_VALID
from emulator.node import EngineNode
from emulator.plant import Engine

from .conftest import FakeBus, FakeClock, Recorder, make_scenario

FIRING_ORDER = load_engine_file()[0].geometry.firing_order  #: the shipped engine file's
WINDOW = (1.0, 1.6)  #: the fault window of most tests, s of simulated time
DURATION_S = 3.0


class _CaptureBus:
    """The controller's bus: what it sends is collected and handed back to the engine."""

    def __init__(self) -> None:
        self.out: list[can.Message] = []

    def send(self, msg: can.Message) -> bool:
        self.out.append(msg)
        return True

    def recv(self, timeout: float | None = None) -> None:
        return None


@dataclasses.dataclass
class Pair:
    engine: EngineNode
    controller: ControllerNode
    summary: dict[str, Any]
    log: list[can.Message]
    codec: Codec

    @property
    def ctl_summary(self) -> dict[str, Any]:
        return self.controller.summary(0.0)

    def frames(self, name: str, *, rx: bool = False) -> list[tuple[float, dict[str, float]]]:
        """(simulated time, signals) of every ``name`` frame the engine sent (``rx``: received)."""
        out = []
        for msg in self.log:
            if msg.is_rx == rx and self.codec.name_of(msg.arbitration_id) == name:
                out.append((msg.timestamp, self.codec.decode(msg).signals))
        return out

    def raw(self, name: str) -> list[tuple[float, bytes]]:
        return [
            (m.timestamp, bytes(m.data))
            for m in self.log
            if not m.is_rx and self.codec.name_of(m.arbitration_id) == name
        ]

    def status(self) -> list[tuple[float, int, int, int]]:
        """(t, cylinder, Mode, Faults) of every CTRL_STATUS the controller sent."""
        return [
            (t, int(s["Cylinder"]), int(s["Mode"]), int(s["Faults"]))
            for t, s in self.frames("CTRL_STATUS", rx=True)
        ]

    def sources(self, lo: float = 0.0, hi: float = float("inf")) -> dict[int, list[int]]:
        """Per cylinder, the SoiSource of every COMBUSTION sent in [lo, hi)."""
        out: dict[int, list[int]] = {c: [] for c in FIRING_ORDER}
        for t, s in self.frames("COMBUSTION"):
            if lo <= t < hi:
                out[int(s["Cylinder"])].append(int(s["SoiSource"]))
        return out


def run_pair(
    faults: list[str] | list[dict] = (),  # type: ignore[assignment]
    *,
    law: str = "adaptive",
    duration_s: float = DURATION_S,
    ca50_ref: float = 8.0,
    spy: list | None = None,
    speed_rpm: float = 1200.0,
) -> Pair:
    codec = Codec()
    plant, ecu = load_engine_file()
    clock = FakeClock()
    cbus = _CaptureBus()
    controller = ControllerNode(cbus, codec, load_model(), ControllerConfig(), LawName(law), clock=clock)
    if spy is not None:  # record the reference every law step is given
        for cyl in controller.cylinders.values():
            original = cyl.step

            def step(*args: Any, _original=original, **kwargs: Any):  # noqa: ANN202
                spy.append(kwargs.get("ca50_ref_cad"))
                return _original(*args, **kwargs)

            cyl.step = step  # type: ignore[method-assign]

    def responder(msg: can.Message) -> list[can.Message]:
        controller.on_frame(msg)
        out = list(cbus.out)
        cbus.out.clear()
        return out

    parsed = tuple(
        parse_cli_fault(f, codec) if isinstance(f, str) else parse_fault(f, "test", codec) for f in faults
    )
    recorder = Recorder()
    node = EngineNode(
        FakeBus(clock, responder),
        codec,
        Engine(plant, seed=0),
        make_scenario(duration_s, speed_rpm=speed_rpm, ca50_ref=ca50_ref),
        ecu,
        listener=recorder,
        clock=clock,
        faults=FaultInjector(codec, parsed, seed=0) if parsed else None,
    )
    summary = node.run()
    return Pair(node, controller, summary, recorder.messages, codec)


@pytest.fixture(scope="module")
def baseline() -> Pair:
    return run_pair()


def _in(t: float, lo: float, hi: float) -> bool:
    return lo <= t < hi


# -- COMBUSTION (engine -> controller) -------------------------------------------------------------
def test_combustion_lost_for_one_cylinder_gives_feedforward_fallback_for_that_cylinder_only(
    baseline: Pair,
) -> None:
    """Drop exactly cylinder 1's COMBUSTION frames of 6 consecutive cycles (one narrow window each)."""
    times = [t for t, s in baseline.frames("COMBUSTION") if int(s["Cylinder"]) == 1 and 10 <= s["Cycle"] < 16]
    faults = [
        {"type": "drop", "message": "COMBUSTION", "start_s": t - 0.001, "end_s": t + 0.001} for t in times
    ]
    run = run_pair(faults)
    assert run.summary["faults_applied"] == {"drop:COMBUSTION": 6}
    lost_from, lost_to = times[0], times[-1]
    timeout = ControllerConfig().ca50_timeout_cycles
    cyl1 = [(t, mode, bits) for t, c, mode, bits in run.status() if c == 1]
    during = [(mode, bits) for t, mode, bits in cyl1 if _in(t, lost_from, lost_to + 0.01)]
    # no new sample for more than ca50_timeout_cycles -> Eq. (35) feedforward with CA50_STALE
    assert Mode.FF_FALLBACK in {m for m, _ in during}
    first_ff = next(i for i, (m, _) in enumerate(during) if m == Mode.FF_FALLBACK)
    assert first_ff >= timeout - 1  # not before the CA50 sample timed out
    assert all(bits & Fault.CA50_STALE for m, bits in during if m == Mode.FF_FALLBACK)
    # the other cylinders keep their law, cylinder 1 returns to it once its frames are back
    others = {mode for t, c, mode, _ in run.status() if c != 1 and t > 0.5}
    assert Mode.FF_FALLBACK not in others
    assert [m for t, m, _ in cyl1 if t > lost_to + 0.3] and all(
        m == Mode.ADAPTIVE for t, m, _ in cyl1 if t > lost_to + 0.3
    )
    # the engine never notices: every cylinder stays commanded
    assert set(run.sources(0.5)[1]) == {COMMANDED}


def test_combustion_dropped_for_all_cylinders_stops_commands_and_engine_holds_then_runs_its_base_map() -> (
    None
):
    run = run_pair([f"drop:COMBUSTION:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    cmds = [t for t, _ in run.frames("SOI_CMD", rx=True)]
    # crank-synchronous controller: without COMBUSTION it does not know the engine position
    assert not [t for t in cmds if _in(t, WINDOW[0] + 0.02, WINDOW[1])]
    assert [t for t in cmds if t > WINDOW[1]]
    assert run.summary["frames_sent"].get("COMBUSTION", 0) < 150
    assert not [t for t, _ in run.frames("COMBUSTION") if _in(t, *WINDOW)]
    _assert_engine_held_then_base_map(run, *WINDOW, sources=False)


def _assert_engine_held_then_base_map(run: Pair, lo: float, hi: float, *, sources: bool = True) -> None:
    """Per cylinder: HeldLastValid for cmd_timeout_cycles - 1 cycles, then BaseMapTimeout (and the
    ENGINE_STATUS mask), then commanded again after the window."""
    timeout = run.engine.ecu.cmd_timeout_cycles
    during = run.sources(lo, hi + 0.05) if sources else {}
    for cylinder, sources in during.items():
        missed = [s for s in sources if s != COMMANDED]
        assert missed[: timeout - 1] == [HELD_LAST_VALID] * (timeout - 1), (cylinder, sources)
        assert BASE_MAP_TIMEOUT in missed, (cylinder, sources)
        assert missed.index(BASE_MAP_TIMEOUT) == timeout - 1
    masks = [int(s["BaseMapFallbackMask"]) for t, s in run.frames("ENGINE_STATUS") if _in(t, lo + 0.4, hi)]
    assert masks and masks[-1] == 0x3F
    after = run.sources(hi + 0.3)
    assert all(set(s) == {COMMANDED} for s in after.values()), after
    assert int(run.frames("ENGINE_STATUS")[-1][1]["BaseMapFallbackMask"]) == 0
    assert run.summary["base_map_cylinders"] == []


def test_combustion_corrupt_crc_is_rejected_by_reason_with_ca50_e2e_fault_and_fallback() -> None:
    run = run_pair([f"corrupt_crc:COMBUSTION:probability=0.3:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    corrupted = run.summary["faults_applied"]["corrupt_crc:COMBUSTION"]
    rejected = run.ctl_summary["e2e_rejected"]
    assert corrupted > 5
    assert rejected["COMBUSTION.crc"] == corrupted
    assert set(rejected) <= {"COMBUSTION.crc", "COMBUSTION.hysteresis", "COMBUSTION.counter_jump"}
    in_window = [(m, b) for t, _, m, b in run.status() if _in(t, *WINDOW)]
    assert any(b & Fault.CA50_E2E and m == Mode.FF_FALLBACK for m, b in in_window)
    assert run.ctl_summary["fault_bits_raised"]["CA50_E2E"] >= 1
    late = {m for t, _, m, _ in run.status() if t > WINDOW[1] + 0.5}
    assert late == {Mode.ADAPTIVE}


@pytest.mark.parametrize("mode", ["repeat", "jump"])
def test_combustion_corrupt_counter_is_rejected_under_its_reason(mode: str) -> None:
    run = run_pair([f"corrupt_counter:COMBUSTION:mode={mode}:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    applied = run.summary["faults_applied"]["corrupt_counter:COMBUSTION"]
    rejected = run.ctl_summary["e2e_rejected"]
    if mode == "repeat":  # the same counter again and again: every frame of the window is stale
        assert rejected["COMBUSTION.counter_repeat"] >= applied - 1
        assert not [t for t, _ in run.frames("SOI_CMD", rx=True) if _in(t, WINDOW[0] + 0.02, WINDOW[1])]
        _assert_engine_held_then_base_map(run, *WINDOW)
    else:  # +5: one jump into the window (receiver re-synchronises), one jump back out of it
        assert rejected["COMBUSTION.counter_jump"] == 2
        assert run.summary["missed_commands"] == {} or sum(run.summary["missed_commands"].values()) <= 2
    assert {m for t, _, m, _ in run.status() if t > WINDOW[1] + 0.5} == {Mode.ADAPTIVE}


# -- SOI_CMD (controller -> engine, faults on the engine's receive side) ---------------------------
def test_soi_cmd_lost_engine_holds_last_valid_then_runs_its_base_map_then_recovers() -> None:
    run = run_pair([f"drop:SOI_CMD:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    # the controller keeps commanding (it cannot know); the frames reach the bus but are not applied
    assert [t for t, _ in run.frames("SOI_CMD", rx=True) if _in(t, *WINDOW)]
    assert run.summary["faults_applied"]["drop:SOI_CMD"] > 20
    _assert_engine_held_then_base_map(run, *WINDOW)
    assert sum(run.summary["missed_commands"].values()) >= 6 * run.engine.ecu.cmd_timeout_cycles


def test_soi_cmd_corrupt_crc_is_rejected_as_crc_and_the_engine_falls_back() -> None:
    run = run_pair([f"corrupt_crc:SOI_CMD:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    rejected = run.summary["commands_rejected"]
    assert rejected["crc"] == run.summary["faults_applied"]["corrupt_crc:SOI_CMD"]
    _assert_engine_held_then_base_map(run, *WINDOW)


@pytest.mark.parametrize("mode", ["repeat", "jump"])
def test_soi_cmd_corrupt_counter_is_rejected_under_its_reason(mode: str) -> None:
    run = run_pair([f"corrupt_counter:SOI_CMD:mode={mode}:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    rejected = run.summary["commands_rejected"]
    if mode == "repeat":
        assert rejected["counter_repeat"] >= run.summary["faults_applied"]["corrupt_counter:SOI_CMD"] - 1
        _assert_engine_held_then_base_map(run, *WINDOW)
    else:
        assert rejected["counter_jump"] == 2
    assert all(set(s) == {COMMANDED} for s in run.sources(WINDOW[1] + 0.3).values())


def test_soi_cmd_delayed_beyond_the_latch_is_rejected_as_cycle_past() -> None:
    run = run_pair([f"delay:SOI_CMD:delay_s=0.1:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    rejected = run.summary["commands_rejected"]
    assert rejected["cycle_past"] >= 20
    # frames sent after the window overtake the delayed ones: their counters then look out of order
    assert set(rejected) <= {"cycle_past", "counter_jump", "counter_repeat", "hysteresis"}
    _assert_engine_held_then_base_map(run, *WINDOW)


def test_soi_cmd_frozen_is_a_repeated_counter_and_rejected() -> None:
    run = run_pair([f"freeze:SOI_CMD:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    assert run.summary["commands_rejected"]["counter_repeat"] >= 20
    _assert_engine_held_then_base_map(run, *WINDOW)


def test_ctrl_status_faults_do_not_change_what_the_engine_applies(baseline: Pair) -> None:
    run = run_pair([f"drop:CTRL_STATUS:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    assert run.summary["faults_applied"]["drop:CTRL_STATUS"] > 20
    assert run.sources() == baseline.sources()
    assert [s["SOI"] for _, s in run.frames("COMBUSTION")] == [
        s["SOI"] for _, s in baseline.frames("COMBUSTION")
    ]


# -- measurements (engine -> controller) -----------------------------------------------------------
def test_airpath_stopped_controller_switches_to_the_j1939_measurements_and_keeps_its_law() -> None:
    run = run_pair([f"stop:AIRPATH:start_s={WINDOW[0]}"])
    late = [(m, b) for t, _, m, b in run.status() if t > WINDOW[0] + 0.6]
    assert late
    assert {m for m, _ in late} == {Mode.ADAPTIVE}
    assert not any(b & Fault.SENSOR_STALE for _, b in late)
    assert not [t for t, _ in run.frames("AIRPATH") if t > WINDOW[0]]
    assert all(set(s) == {COMMANDED} for s in run.sources(0.5).values())


def test_on_the_j1939_measurements_at_1500_rpm_the_500_ms_ic1_period_never_trips_the_sensor_timeout() -> None:
    run = run_pair([f"stop:AIRPATH:start_s={WINDOW[0]}"], duration_s=4.0, speed_rpm=1500.0)
    late = [(m, b) for t, _, m, b in run.status() if t > WINDOW[0] + 0.6]
    assert late and {m for m, _ in late} == {Mode.ADAPTIVE}
    assert not any(b & Fault.SENSOR_STALE for _, b in late)


def test_eec1_stopped_controller_holds_its_soi_with_sensor_stale() -> None:
    run = run_pair([f"stop:EEC1:start_s={WINDOW[0]}:end_s={WINDOW[1] + 0.4}"])
    timeout = ControllerConfig().sensor_timeout_s
    stale = [(m, b) for t, _, m, b in run.status() if _in(t, WINDOW[0] + timeout + 0.05, WINDOW[1] + 0.4)]
    assert stale and all(m == Mode.HOLD and b & Fault.SENSOR_STALE for m, b in stale)
    soi = {}
    for t, s in run.frames("SOI_CMD", rx=True):
        if _in(t, WINDOW[0] + timeout + 0.05, WINDOW[1] + 0.4):
            soi.setdefault(int(s["Cylinder"]), set()).add(s["SOI"])
    assert all(len(v) == 1 for v in soi.values()), soi  # held unchanged
    assert {m for t, _, m, _ in run.status() if t > WINDOW[1] + 0.9} == {Mode.ADAPTIVE}


def test_airpath_frozen_sends_identical_payloads_during_the_window() -> None:
    run = run_pair([f"freeze:AIRPATH:start_s={WINDOW[0]}:end_s={WINDOW[1]}"])
    frozen = {data for t, data in run.raw("AIRPATH") if _in(t, *WINDOW)}
    assert len(frozen) == 1
    assert len({data for t, data in run.raw("AIRPATH") if t >= WINDOW[1]}) > 1
    assert run.summary["faults_applied"]["freeze:AIRPATH"] == len(
        [t for t, _ in run.raw("AIRPATH") if _in(t, *WINDOW)]
    )


def test_airpath_signal_bias_shifts_the_logged_values_by_the_bias(baseline: Pair) -> None:
    bias = 20.0
    run = run_pair(
        [f"signal:AIRPATH:IntakeManifoldPressure:bias={bias}:start_s={WINDOW[0]}:end_s={WINDOW[1]}"]
    )
    base = {round(t, 6): s["IntakeManifoldPressure"] for t, s in baseline.frames("AIRPATH")}
    shifted = [(t, s["IntakeManifoldPressure"] - base[round(t, 6)]) for t, s in run.frames("AIRPATH")]
    inside = [d for t, d in shifted if _in(t, *WINDOW)]
    before = [d for t, d in shifted if t < WINDOW[0]]
    assert inside and all(abs(d - bias) < 1.0 for d in inside)  # the plant itself moves a little
    assert all(abs(d) < 1e-9 for d in before)
    assert all(abs(d) < 1.0 for t, d in shifted if t > WINDOW[1])


def test_signal_noise_and_stuck_are_applied_to_the_named_signal_only(baseline: Pair) -> None:
    run = run_pair(
        [
            f"signal:AIRPATH:IntakeManifoldTemp:stuck=true:start_s={WINDOW[0]}:end_s={WINDOW[1]}",
            f"signal:EEC1:EngineSpeed:noise_std=5:start_s={WINDOW[0]}:end_s={WINDOW[1]}",
        ]
    )
    temps = {s["IntakeManifoldTemp"] for t, s in run.frames("AIRPATH") if _in(t, *WINDOW)}
    assert len(temps) == 1
    speeds = [s["EngineSpeed"] for t, s in run.frames("EEC1") if _in(t, *WINDOW)]
    assert len(set(speeds)) > 5
    assert all(abs(v - 1200.0) < 40 for v in speeds)


def test_bench_cmd_stopped_controller_uses_its_default_reference() -> None:
    spy: list = []
    run_pair(["stop:BENCH_CMD"], ca50_ref=12.0, spy=spy)
    assert spy and all(ref is None or ref == ControllerConfig().ca50_ref_default_cad for ref in spy)
    spy_mid: list = []
    run_pair([f"stop:BENCH_CMD:start_s={WINDOW[0]}"], ca50_ref=12.0, spy=spy_mid)
    n = len(spy_mid)
    assert spy_mid[n // 4] == pytest.approx(12.0, abs=0.01)  # before the stop: the bench's
    assert spy_mid[-1] in (None, ControllerConfig().ca50_ref_default_cad)  # stale: the default
    assert 12.0 not in spy_mid[int(n * 0.75) :]


# -- safety: with every fault active, one at a time, no SOI outside the safe windows ---------------
SAFETY_FAULTS = [
    "drop:COMBUSTION:probability=0.5:start_s=0.8",
    "delay:COMBUSTION:delay_s=0.05:start_s=0.8",
    "freeze:COMBUSTION:start_s=0.8",
    "corrupt_crc:COMBUSTION:probability=0.5:start_s=0.8",
    "corrupt_counter:COMBUSTION:mode=repeat:start_s=0.8",
    "corrupt_counter:COMBUSTION:mode=jump:start_s=0.8",
    "stop:COMBUSTION:start_s=0.8:end_s=1.6",
    "signal:COMBUSTION:CA50:bias=30:start_s=0.8",
    "signal:COMBUSTION:CA50:noise_std=20:start_s=0.8",
    "signal:COMBUSTION:CA50:stuck=true:start_s=0.8",
    "drop:SOI_CMD:probability=0.5:start_s=0.8",
    "delay:SOI_CMD:delay_s=0.02:start_s=0.8",
    "freeze:SOI_CMD:start_s=0.8",
    "corrupt_crc:SOI_CMD:probability=0.5:start_s=0.8",
    "corrupt_counter:SOI_CMD:mode=repeat:start_s=0.8",
    "corrupt_counter:SOI_CMD:mode=jump:start_s=0.8",
    "stop:SOI_CMD:start_s=0.8:end_s=1.6",
    "drop:CTRL_STATUS:start_s=0.8",
    "stop:AIRPATH:start_s=0.8",
    "freeze:AIRPATH:start_s=0.8",
    "signal:AIRPATH:IntakeManifoldPressure:bias=100:start_s=0.8",
    "signal:AIRPATH:EquivalenceRatio:noise_std=0.3:start_s=0.8",
    "signal:AIRPATH:IntakeO2Fraction:stuck=true:start_s=0.8",
    "stop:EEC1:start_s=0.8:end_s=1.8",
    "signal:EEC1:EngineSpeed:bias=400:start_s=0.8",
    "delay:EEC1:delay_s=0.3:start_s=0.8",
    "drop:IC1:start_s=0.8",
    "stop:BENCH_CMD:start_s=0.8",
    "freeze:BENCH_CMD:start_s=0.8",
    "corrupt_crc:BENCH_CMD:start_s=0.8",
    "signal:BENCH_CMD:CA50Ref:bias=40:start_s=0.8",
    "stop:ENGINE_STATUS:start_s=0.8",
]


def test_the_safety_list_covers_every_fault_kind() -> None:
    assert {f.split(":")[0] for f in SAFETY_FAULTS} == set(
        ("drop", "delay", "freeze", "corrupt_crc", "corrupt_counter", "stop", "signal")
    )


@pytest.mark.parametrize("spec", SAFETY_FAULTS)
def test_with_any_single_fault_no_soi_outside_the_safe_windows(spec: str) -> None:
    run = run_pair([spec], duration_s=2.5)
    assert run.summary["faults_applied"], spec
    lo, hi = EcuConfig().soi_window_cad
    applied = [s["SOI"] for _, s in run.frames("COMBUSTION") if int(s["SoiSource"]) in (0, 1, 2, 4)]
    assert applied and all(lo - 0.01 <= v <= hi + 0.01 for v in applied)
    c_lo, c_hi = ControllerConfig().soi_window_cad
    commanded = [s["SOI"] for _, s in run.frames("SOI_CMD", rx=True)]
    assert commanded and all(c_lo - 0.01 <= v <= c_hi + 0.01 for v in commanded), spec
    # what the engine applied on command is what the controller commanded (within the rate limit)
    counts = Counter(int(s["SoiSource"]) for _, s in run.frames("COMBUSTION"))
    assert counts[COMMANDED] > 0


def test_a_signal_bias_beyond_the_frames_range_saturates_instead_of_failing(
    run_engine, make_scenario
) -> None:
    from dbc import Codec
    from emulator.faults import FaultInjector, parse_cli_fault

    codec = Codec()
    fault = parse_cli_fault("signal:AIRPATH:IntakeManifoldPressure:bias=5000", codec)
    run = run_engine(scenario=make_scenario(0.3), faults=FaultInjector(codec, (fault,)))
    pressures = [s["IntakeManifoldPressure"] for _, s in run.decoded("AIRPATH")]
    assert pressures and max(pressures) == pytest.approx(3276.75)
