"""Tests of controller.supervisor: wire values, config loading, every fallback path."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from controller import model as M
from controller.laws import AdaptiveLaw, Ca50Feedback, Measurements
from controller.pid import PidGains
from controller.supervisor import (
    Ca50Input,
    ConfigError,
    ControllerConfig,
    CylinderController,
    Fault,
    LawName,
    Mode,
    Supervisor,
    load_controller_config,
)

MEAS = Measurements(1200.0, 2.0, 300.0, 0.21, 0.17, 0.05, 0.7)


def _tame_model() -> M.ControlModel:
    """Paper structure, coefficients keeping the SOI inside the window (T_IVC = 1.1 T_im, P_IVC = P_im)."""
    paper = M.load_model(M.MODELS_DIR / "paper.yaml")
    cyl = M.CylinderCoefficients(c1=0.0, c2=1.1, c3=0.0, c4=0.0, c5=0.0, c6=0.0, c7=0.0, c8=0.0, c9=0.0)
    comb = dataclasses.replace(paper.combustion, c18=1.0)
    return M.ControlModel(units=paper.units, cylinders=(cyl,) * 6, combustion=comb)


MODEL = _tame_model()
GOOD_AGE_S = 0.01


def _fb(cycle: int, ca50: float = 8.5, soi: float = -1.0) -> Ca50Input:
    return Ca50Input(Ca50Feedback(ca50, soi, cycle=cycle), fresh=True, e2e_ok=True)


def test_tame_model_soi_inside_window() -> None:
    assert (
        -12.0
        < M.soi_feedforward(MODEL, 1, 8.0, -6.0, speed_rpm=1200, p_im_bar=2, t_im_K=300, egr=0.25, phi=0.7)
        < 2.0
    )


@pytest.mark.parametrize(
    ("member", "value"),
    [
        (Mode.NONE, 0),
        (Mode.ADAPTIVE, 1),
        (Mode.FEEDFORWARD, 2),
        (Mode.PID, 3),
        (Mode.FF_FALLBACK, 4),
        (Mode.HOLD, 5),
    ],
)
def test_mode_wire_values(member: Mode, value: int) -> None:
    assert int(member) == value


@pytest.mark.parametrize(
    ("member", "value"),
    [
        (Fault.SENSOR_STALE, 1),
        (Fault.CA50_STALE, 2),
        (Fault.CA50_E2E, 4),
        (Fault.SATURATED, 8),
        (Fault.RATE_LIMITED, 16),
    ],
)
def test_fault_wire_values(member: Fault, value: int) -> None:
    assert int(member) == value


# ------------------------------------------------------------------------------------------ config


def test_config_defaults() -> None:
    c = load_controller_config(None)
    assert c == ControllerConfig()
    assert (c.law, c.soi_window_cad, c.soi_rate_cad_per_cycle, c.observer_gain, c.x_r_mean) == (
        LawName.ADAPTIVE, (-12.0, 2.0), 2.0, 0.3, 0.0642,
    )  # fmt: skip
    assert (c.ca50_ref_default_cad, c.ca50_timeout_cycles, c.sensor_timeout_s, c.source_address) == (
        8.0,
        3,
        0.5,
        0x27,
    )
    assert (c.base_soi_cad, c.pid, c.model_file) == (-6.0, PidGains(0.05, 0.1, 0.0), None)


def test_config_from_file(tmp_path: Path) -> None:
    p = tmp_path / "ctl.yaml"
    p.write_text(
        "law: pid\nsoi_window_cad: [-10, 1]\nsoi_rate_cad_per_cycle: 1.5\npid: {ki: 0.2}\n"
        "source_address: 0x28\nca50_timeout_cycles: 5\nmodel_file: models/x.yaml\n",
        encoding="utf-8",
    )
    c = load_controller_config(p)
    assert (c.law, c.soi_window_cad, c.soi_rate_cad_per_cycle, c.pid.ki, c.pid.kp) == (
        "pid",
        (-10.0, 1.0),
        1.5,
        0.2,
        0.05,
    )
    assert (c.source_address, c.ca50_timeout_cycles, c.model_file) == (
        0x28,
        5,
        str(tmp_path / "models/x.yaml"),
    )


def test_the_firing_order_is_a_controller_setting_with_the_maxxforce_default(tmp_path: Path) -> None:
    assert ControllerConfig().firing_order == (1, 5, 3, 6, 2, 4)
    p = tmp_path / "ctl.yaml"
    p.write_text("firing_order: [1, 4, 2, 6, 3, 5]\n", encoding="utf-8")
    assert load_controller_config(p).firing_order == (1, 4, 2, 6, 3, 5)


def test_a_bad_direct_construction_is_refused_as_well() -> None:
    with pytest.raises(ValueError, match="observer_gain"):
        ControllerConfig(observer_gain=2.5)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("lawz: pid\n", "lawz"),
        ("law: mpc\n", "law"),
        ("pid: {kq: 1}\n", "pid.kq"),
        ("pid: {kp: -1}\n", "pid"),
        ("soi_window_cad: [1]\n", "soi_window_cad"),
        ("soi_window_cad: [2, -12]\n", "soi_window_cad: expected [min, max] with min < max"),
        ("observer_gain: 2.5\n", "observer_gain"),
        ("ca50_timeout_cycles: 2.5\n", "ca50_timeout_cycles"),
        ("sensor_timeout_s: .nan\n", "sensor_timeout_s"),
        ("source_address: 300\n", "source_address"),
        ("base_soi_cad: 5\n", "base_soi_cad"),
        ("- 1\n", "expected a mapping"),
        ("firing_order: [1, 5, 3, 6, 2]\n", "firing_order: expected 6 values"),
        ("firing_order: [1, 5, 3, 6, 2, 2]\n", "firing_order: expected each cylinder 1..6 once"),
        ("sensor_timeout_s: 0\n", "sensor_timeout_s: expected > 0 and <= 60 s, got 0"),
    ],
)
def test_bad_config_names_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_controller_config(p)
    assert str(p) in str(exc.value) and key in str(exc.value)


# ------------------------------------------------------------------------------------------ modes


def test_law_none_gives_mode_none_base_soi() -> None:
    c = CylinderController(1, MODEL)
    r = c.step(None, MEAS, sensors_age_s=GOOD_AGE_S)
    assert (r.mode, r.soi_cad, r.faults) == (Mode.NONE, -6.0, Fault.NONE)


def test_feedforward_needs_no_ca50() -> None:
    c = CylinderController(1, MODEL)
    r = c.step("feedforward", MEAS, sensors_age_s=GOOD_AGE_S)
    assert r.mode == Mode.FEEDFORWARD
    assert not r.faults & (Fault.CA50_STALE | Fault.CA50_E2E)


@pytest.mark.parametrize("law", ["adaptive", "pid"])
def test_closed_loop_without_ca50_starts_in_ff_fallback(law: str) -> None:
    c = CylinderController(1, MODEL)
    r = c.step(law, MEAS, sensors_age_s=GOOD_AGE_S, ca50=None)
    assert r.mode == Mode.FF_FALLBACK and r.faults & Fault.CA50_STALE


@pytest.mark.parametrize(("law", "mode"), [("adaptive", Mode.ADAPTIVE), ("pid", Mode.PID)])
def test_ca50_timeout_cycles_boundary_and_recovery(law: str, mode: Mode) -> None:
    c = CylinderController(1, MODEL)
    assert c.step(law, MEAS, sensors_age_s=GOOD_AGE_S, ca50=_fb(0)).mode == mode
    # Same sample repeated: stale after more than ca50_timeout_cycles (3) cycles without a new one.
    modes = [c.step(law, MEAS, sensors_age_s=GOOD_AGE_S, ca50=_fb(0)).mode for _ in range(4)]
    assert modes == [mode, mode, mode, Mode.FF_FALLBACK]
    r = c.step(law, MEAS, sensors_age_s=GOOD_AGE_S, ca50=_fb(1))
    assert r.mode == mode and not r.faults & Fault.CA50_STALE


@pytest.mark.parametrize(
    ("ca50", "fault"),
    [
        (Ca50Input(Ca50Feedback(8.5, -1.0, 0), fresh=False, e2e_ok=True), Fault.CA50_STALE),
        (Ca50Input(Ca50Feedback(8.5, -1.0, 0), fresh=True, e2e_ok=False), Fault.CA50_E2E),
    ],
)
def test_unhealthy_ca50_flag_gives_ff_fallback(ca50: Ca50Input, fault: Fault) -> None:
    c = CylinderController(1, MODEL)
    c.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=_fb(0))
    r = c.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=ca50)
    assert r.mode == Mode.FF_FALLBACK and r.faults & fault


def test_ff_fallback_command_equals_feedforward_eq35() -> None:
    c = CylinderController(1, MODEL)
    r = c.step("pid", MEAS, sensors_age_s=GOOD_AGE_S, ca50=None)
    ff = M.soi_feedforward(MODEL, 1, 8.0, -6.0, speed_rpm=1200, p_im_bar=2, t_im_K=300, egr=0.25, phi=0.7)
    expected = min(max(min(max(ff, -12.0), 2.0), -6.0 - 2.0), -6.0 + 2.0)  # window, then 2 CAD/cycle from -6
    assert r.soi_cad == pytest.approx(expected)


def test_adaptive_observer_reinitialised_after_ff_fallback() -> None:
    c = CylinderController(1, MODEL)
    for k in range(5):
        c.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=_fb(k, ca50=11.0, soi=c.soi_cad))
    drifted = c.adaptive.x1_hat
    c.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=Ca50Input(None, fresh=False))
    soi_before = c.soi_cad
    fb = _fb(99, ca50=8.2, soi=soi_before)
    r = c.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=fb)
    fresh = AdaptiveLaw(MODEL, 1)
    fresh.command(MEAS, 8.0, soi_before, fb.feedback)
    assert r.mode == Mode.ADAPTIVE
    assert (r.x1_hat, r.x2_hat) == (pytest.approx(fresh.x1_hat), pytest.approx(fresh.x2_hat))
    assert r.x1_hat != pytest.approx(drifted)


@pytest.mark.parametrize(
    ("meas", "age_s"),
    [
        (None, GOOD_AGE_S),
        (MEAS, 0.5 + 1e-9),
        (MEAS, math.nan),
        (dataclasses.replace(MEAS, p_im_bar=math.nan), GOOD_AGE_S),
        (dataclasses.replace(MEAS, x_o2_exh=0.21), GOOD_AGE_S),
    ],
)
@pytest.mark.parametrize("law", ["adaptive", "feedforward", "pid"])
def test_sensor_stale_gives_hold_with_held_soi(meas: Measurements | None, age_s: float, law: str) -> None:
    c = CylinderController(1, MODEL)
    for k in range(3):
        c.step(law, MEAS, sensors_age_s=GOOD_AGE_S, ca50=_fb(k, soi=c.soi_cad))
    held = c.soi_cad
    r = c.step(law, meas, sensors_age_s=age_s, ca50=_fb(3, soi=held))
    assert (r.mode, r.soi_cad) == (Mode.HOLD, held)
    assert r.faults & Fault.SENSOR_STALE


def test_sensor_age_at_timeout_is_not_stale() -> None:
    c = CylinderController(1, MODEL)
    assert c.step("feedforward", MEAS, sensors_age_s=0.5).mode == Mode.FEEDFORWARD


def test_saturated_and_rate_limited_fault_bits_with_paper_model() -> None:
    # Paper Table 3 T_IVC is implausibly low, so Eq. (35) asks for a very early SOI: limiter engages.
    c = CylinderController(1, M.load_model(M.MODELS_DIR / "paper.yaml"))
    r = c.step("feedforward", MEAS, sensors_age_s=GOOD_AGE_S)
    assert r.faults & Fault.SATURATED and r.faults & Fault.RATE_LIMITED
    assert r.soi_cad == -8.0


def test_supervisor_six_cylinders() -> None:
    s = Supervisor(MODEL)
    out = s.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=[_fb(0)] * 3 + [None] * 3, ca50_ref_cad=9.0)
    assert [r.cylinder for r in out] == [1, 2, 3, 4, 5, 6]
    assert [r.mode for r in out] == [Mode.ADAPTIVE] * 3 + [Mode.FF_FALLBACK] * 3
    with pytest.raises(ValueError, match="6 CA50 inputs"):
        s.step("adaptive", MEAS, sensors_age_s=GOOD_AGE_S, ca50=[None])
