"""Tests of controller.laws, .pid and .limiter: hand arithmetic, the Appendix contraction, limiter
boundaries, anti-windup."""

from __future__ import annotations

import math

import pytest

from controller import model as M
from controller.laws import AdaptiveLaw, Ca50Feedback, FeedforwardLaw, Measurements
from controller.limiter import SoiLimiter, SoiLimits
from controller.pid import PidGains, PidLaw

MEAS = Measurements(
    speed_rpm=1200.0, p_im_bar=2.0, t_im_K=300.0, x_o2_amb=0.21, x_o2_int=0.17, x_o2_exh=0.05, phi=0.7
)
EGR = (0.21 - 0.17) / (0.21 - 0.05)  # Eq. (1): 0.25
ALPHA = 1200.0 * 0.7 ** (-0.0756)  # Eq. (17), Table 5 c12
BETA = 0.7**0.628  # Eq. (18), Table 5 c17


@pytest.fixture(scope="module")
def paper() -> M.ControlModel:
    return M.load_model(M.MODELS_DIR / "paper.yaml")


def _hand_states_cyl1(soi_cad: float) -> tuple[float, float]:
    """x1, x2 of Eqs. (15)-(16) for cylinder 1 at MEAS, written out (P bar, N rpm, T K, EGR %)."""
    egr_pct = 100.0 * EGR
    t_ivc = (-7.35e-4 * 300.0**2 + 0.842 * 300.0 - 12.1) * 0.7**0.111 * 1200.0**-0.167 * 2.0**0.06
    t_ivc /= (1 + egr_pct) ** 0.0204
    p_ivc = 300.0**-0.058 * 1200.0**0.081 * 2.0
    r = M.cylinder_volume_m3(-148.5) / M.cylinder_volume_m3(soi_cad)
    p_soi, t_soi = p_ivc * r**1.25, t_ivc * r**0.25
    x1 = (1.11e-5 * egr_pct + 8.03e-4) * math.exp(8.22e4 * p_soi**-1.15 / t_soi)
    x2 = 0.0251 * (1 + EGR + 0.0642) ** 4.59
    return x1, x2


def test_measurements_egr_fraction() -> None:
    assert MEAS.egr == pytest.approx(0.25)
    assert MEAS.is_valid()


@pytest.mark.parametrize(
    "bad",
    [
        dict(speed_rpm=math.nan),
        dict(p_im_bar=0.0),
        dict(t_im_K=-1.0),
        dict(phi=math.inf),
        dict(x_o2_exh=0.21),  # Eq. (1) denominator zero
        dict(x_o2_int=0.25),  # EGR < 0
    ],
)
def test_measurements_invalid(bad: dict) -> None:
    import dataclasses

    assert not dataclasses.replace(MEAS, **bad).is_valid()


# ------------------------------------------------------------------------------------------ feedforward


@pytest.mark.parametrize("soi_prev_cad", [-12.0, -6.0, 2.0])
def test_feedforward_soi_cad_eq35_by_hand(paper: M.ControlModel, soi_prev_cad: float) -> None:
    x1, x2 = _hand_states_cyl1(soi_prev_cad)
    law = FeedforwardLaw(paper, 1)
    got = law.command(MEAS, 8.0, soi_prev_cad, Ca50Feedback(99.0, 0.0))
    assert got == pytest.approx(8.0 - ALPHA * x1 - BETA * x2, rel=1e-10)


# ------------------------------------------------------------------------------------------ adaptive


def test_adaptive_first_command_cad_initialised_from_model(paper: M.ControlModel) -> None:
    x1, x2 = _hand_states_cyl1(-6.0)
    law = AdaptiveLaw(paper, 1)
    u = law.command(MEAS, 8.0, -6.0)
    assert (law.x1_hat, law.x2_hat) == (pytest.approx(x1), pytest.approx(x2))
    assert u == pytest.approx(8.0 - ALPHA * x1 - BETA * x2, rel=1e-10)  # Eq. (20)


def test_adaptive_observer_step_eq32_33_by_hand(paper: M.ControlModel) -> None:
    x1, x2 = _hand_states_cyl1(-6.0)
    law = AdaptiveLaw(paper, 1)
    law.command(MEAS, 8.0, -6.0)
    y, u_applied = 9.5, -7.0
    ybar = u_applied + ALPHA * x1 + BETA * x2  # Eq. (22)
    k = 0.3 / (ALPHA**2 + BETA**2)  # Eq. (31)
    x1n, x2n = x1 + k * ALPHA * (y - ybar), x2 + k * BETA * (y - ybar)  # Eqs. (32)-(33)
    u = law.command(MEAS, 8.0, u_applied, Ca50Feedback(y, u_applied, cycle=1))
    assert law.x1_hat == pytest.approx(x1n, rel=1e-12)
    assert law.x2_hat == pytest.approx(x2n, rel=1e-12)
    assert u == pytest.approx(8.0 - ALPHA * x1n - BETA * x2n, rel=1e-10)


def test_adaptive_repeated_cycle_does_not_update_twice(paper: M.ControlModel) -> None:
    law = AdaptiveLaw(paper, 1)
    law.command(MEAS, 8.0, -6.0)
    fb = Ca50Feedback(9.5, -7.0, cycle=5)
    law.command(MEAS, 8.0, -7.0, fb)
    once = (law.x1_hat, law.x2_hat)
    law.command(MEAS, 8.0, -7.0, fb)
    assert (law.x1_hat, law.x2_hat) == once


@pytest.mark.parametrize("gain", [0.05, 0.3, 0.5, 0.8, 1.5, 1.9])
def test_adaptive_squared_error_contracts_by_one_minus_gain_squared(
    paper: M.ControlModel, gain: float
) -> None:
    # Appendix Eqs. (36)-(48): synthetic linear plant y = u + alpha x1 + beta x2, constant true states.
    x1_true, x2_true = 0.004, 3.0
    law = AdaptiveLaw(paper, 1, observer_gain=gain)
    y_d, soi = 8.0, -6.0
    u = law.command(MEAS, y_d, soi)
    prev_v = None
    for k in range(8):
        y = u + ALPHA * x1_true + BETA * x2_true
        v = (y_d - y) ** 2  # Eq. (36)
        if prev_v is not None:
            assert v / prev_v == pytest.approx((1.0 - gain) ** 2, abs=1e-9)
        prev_v = v
        u = law.command(MEAS, y_d, u, Ca50Feedback(y, u, cycle=k))


def test_adaptive_gain_0p3_ratio_is_0p49(paper: M.ControlModel) -> None:
    law = AdaptiveLaw(paper, 2)
    u = law.command(MEAS, 8.0, -6.0)
    errs = []
    for k in range(4):
        y = u + ALPHA * 0.01 + BETA * 2.0
        errs.append((8.0 - y) ** 2)
        u = law.command(MEAS, 8.0, u, Ca50Feedback(y, u, cycle=k))
    assert [b / a for a, b in zip(errs, errs[1:], strict=False)] == pytest.approx([0.49] * 3, abs=1e-9)


def test_adaptive_under_saturation_prediction_error_contracts(paper: M.ControlModel) -> None:
    # The applied SOI is stuck at the window (not the commanded u): ybar (Eq. 22) with u_applied keeps
    # the observer a model-error estimator, so alpha x1_hat + beta x2_hat -> alpha x1 + beta x2.
    x1_true, x2_true = 0.004, 3.0
    law = AdaptiveLaw(paper, 1)
    law.command(MEAS, 8.0, -12.0)
    u_applied = -12.0
    truth = ALPHA * x1_true + BETA * x2_true
    pred_errors = []
    for k in range(6):
        y = u_applied + truth
        pred_errors.append(truth - (ALPHA * law.x1_hat + BETA * law.x2_hat))
        law.command(MEAS, 8.0, u_applied, Ca50Feedback(y, u_applied, cycle=k))
    ratios = [b / a for a, b in zip(pred_errors, pred_errors[1:], strict=False)]
    assert ratios == pytest.approx([0.7] * 5, abs=1e-9)


def test_adaptive_reset_reinitialises_from_model(paper: M.ControlModel) -> None:
    law = AdaptiveLaw(paper, 1)
    law.command(MEAS, 8.0, -6.0)
    law.command(MEAS, 8.0, -6.0, Ca50Feedback(12.0, -6.0))
    law.reset()
    assert law.x1_hat is None
    law.command(MEAS, 8.0, -4.0)
    assert law.x1_hat == pytest.approx(_hand_states_cyl1(-4.0)[0])


@pytest.mark.parametrize("gain", [0.0, -0.1, 2.0])
def test_adaptive_rejects_unstable_gain(paper: M.ControlModel, gain: float) -> None:
    with pytest.raises(ValueError, match="observer_gain"):
        AdaptiveLaw(paper, 1, observer_gain=gain)


# ------------------------------------------------------------------------------------------ PID


def test_pid_first_step_cad_by_hand() -> None:
    pid = PidLaw(PidGains(kp=0.05, ki=0.1, kd=0.2), base_soi_cad=-6.0)
    assert pid.command(MEAS, 8.0, -6.0) == -6.0  # no sample yet: base
    # e = 8 - 10 = -2 -> -6 + 0.05*-2 + 0.1*-2 = -6.3
    assert pid.command(MEAS, 8.0, -6.0, Ca50Feedback(10.0, -6.0)) == pytest.approx(-6.3)
    # e = 8 - 9 = -1; I = -0.2 - 0.1 = -0.3; D = -0.2 * (9 - 10) = 0.2 -> -6 - 0.05 - 0.3 + 0.2
    assert pid.command(MEAS, 8.0, -6.3, Ca50Feedback(9.0, -6.3)) == pytest.approx(-6.15)


def test_pid_holds_output_without_new_sample() -> None:
    pid = PidLaw()
    out = pid.command(MEAS, 8.0, -6.0, Ca50Feedback(10.0, -6.0, cycle=1))
    assert pid.command(MEAS, 8.0, -6.0, Ca50Feedback(10.0, -6.0, cycle=1)) == out
    assert pid.command(MEAS, 8.0, -6.0, None) == out


@pytest.mark.parametrize("plant_gain", [0.8, 0.9, 1.0])
def test_pid_defaults_settle_in_20_to_60_cycles(plant_gain: float) -> None:
    # Plant CA50 = g SOI + d with a one-cycle measurement delay, limiter in the loop.
    d = 8.0 + plant_gain * 2.0  # the SOI that gives CA50 = 8 is -2.0 CAD
    pid, lim = PidLaw(), SoiLimiter()
    soi, settled_at = -6.0, None
    for k in range(200):
        ca50 = plant_gain * soi + d
        if abs(ca50 - 8.0) > 0.02 * abs(plant_gain * (-6.0 + 2.0)):
            settled_at = None
        elif settled_at is None:
            settled_at = k
        soi = lim.apply(pid.command(MEAS, 8.0, soi, Ca50Feedback(ca50, soi)), soi).soi_cad
    assert settled_at is not None and 20 <= settled_at <= 60
    assert soi == pytest.approx(-2.0, abs=1e-6)


def test_pid_anti_windup_integrator_frozen_while_saturated() -> None:
    # Plant cannot reach the reference: CA50 stays 5 CAD early even at the max SOI.
    pid, lim = PidLaw(PidGains(kp=0.05, ki=0.5)), SoiLimiter()
    soi, history = -6.0, []
    for _ in range(60):
        ca50 = 3.0  # reference 8 -> e = +5 forever
        out = pid.command(MEAS, 8.0, soi, Ca50Feedback(ca50, soi))
        soi = lim.apply(out, soi).soi_cad
        history.append(pid.integrator_cad)
    assert max(history) <= 2.0 - (-6.0)  # base + I never beyond the window
    saturated = history[history.index(max(history)) :]
    assert all(b <= a for a, b in zip(saturated, saturated[1:], strict=False))
    # Recovery is immediate once the error reverses: no wound-up integrator to unwind.
    out = pid.command(MEAS, 8.0, soi, Ca50Feedback(9.0, soi))
    assert out < 2.0


def test_pid_bumpless_reset_cad() -> None:
    pid = PidLaw(base_soi_cad=-6.0)
    pid.reset(-9.0)
    assert pid.integrator_cad == pytest.approx(-3.0)
    assert pid.command(MEAS, 8.0, -9.0) == pytest.approx(-9.0)


# ------------------------------------------------------------------------------------------ limiter

EPS = 1e-9


@pytest.mark.parametrize(
    ("request_cad", "expected_cad", "saturated"),
    [
        (2.0 - EPS, 2.0 - EPS, False),
        (2.0, 2.0, False),
        (2.0 + EPS, 2.0, True),
        (-12.0 + EPS, -12.0 + EPS, False),
        (-12.0, -12.0, False),
        (-12.0 - EPS, -12.0, True),
    ],
)
def test_limiter_window_boundary_cad(request_cad: float, expected_cad: float, saturated: bool) -> None:
    prev = expected_cad  # no rate limiting in this sweep
    r = SoiLimiter().apply(request_cad, prev)
    assert (r.soi_cad, r.saturated, r.rate_limited) == (expected_cad, saturated, False)


@pytest.mark.parametrize(
    ("request_cad", "expected_cad", "rate_limited"),
    [
        (-4.0 + 2.0 - EPS, -4.0 + 2.0 - EPS, False),
        (-4.0 + 2.0, -2.0, False),
        (-4.0 + 2.0 + EPS, -2.0, True),
        (-4.0 - 2.0 + EPS, -4.0 - 2.0 + EPS, False),
        (-4.0 - 2.0, -6.0, False),
        (-4.0 - 2.0 - EPS, -6.0, True),
        (1.5, -2.0, True),
    ],
)
def test_limiter_rate_boundary_cad_per_cycle(
    request_cad: float, expected_cad: float, rate_limited: bool
) -> None:
    r = SoiLimiter().apply(request_cad, -4.0)
    assert r.soi_cad == pytest.approx(expected_cad, abs=1e-12)
    assert (r.saturated, r.rate_limited) == (False, rate_limited)


def test_limiter_saturated_and_rate_limited_together() -> None:
    r = SoiLimiter().apply(10.0, -4.0)
    assert (r.soi_cad, r.saturated, r.rate_limited) == (-2.0, True, True)


def test_limiter_previous_outside_window_still_clipped() -> None:
    r = SoiLimiter(SoiLimits(-12.0, 2.0, 2.0)).apply(0.0, 5.0)
    assert r.soi_cad == 2.0


@pytest.mark.parametrize("request_cad", [math.nan, math.inf, -math.inf])
def test_limiter_non_finite_holds_previous(request_cad: float) -> None:
    r = SoiLimiter().apply(request_cad, -5.0)
    assert (r.soi_cad, r.saturated) == (-5.0, True)
    with pytest.raises(ValueError, match="finite"):
        SoiLimiter().apply(math.nan, None)


def test_limiter_first_command_only_window() -> None:
    r = SoiLimiter().apply(-20.0, None)
    assert (r.soi_cad, r.saturated, r.rate_limited) == (-12.0, True, False)


@pytest.mark.parametrize(
    "kwargs", [dict(min_cad=2.0, max_cad=-12.0), dict(rate_cad_per_cycle=0.0), dict(max_cad=math.nan)]
)
def test_limits_reject_invalid(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        SoiLimits(**kwargs)


def test_egr_a_hair_below_zero_from_intake_o2_quantisation_reads_as_zero() -> None:
    from controller.laws import Measurements

    meas = Measurements(1200.0, 2.0, 300.0, 0.2314, 0.23140000000000002, 0.12, 0.5)
    assert meas.egr == 0.0 and meas.is_valid()


def test_egr_clearly_negative_makes_the_measurements_invalid() -> None:
    from controller.laws import Measurements

    meas = Measurements(1200.0, 2.0, 300.0, 0.2314, 0.2314 + 0.005, 0.12, 0.5)  # Eq. (1) gives -0.045
    assert not meas.is_valid()
