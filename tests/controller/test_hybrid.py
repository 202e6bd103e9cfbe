"""The hybrid law (controller.hybrid) against a synthetic engine that is *not* the controller's model.

The synthetic engine: CA50 = SOI + tau N 6/1000 + burn, an ignition delay in milliseconds (it takes a
time, so it grows with speed) and a burn in CAD, each a simple function of boost, EGR and phi with
its own constants; its error relative to the controller's calibrated model therefore changes with
the operating point, as a real engine's does.
"""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from controller.config import ControllerConfig
from controller.hybrid import HybridConfig, HybridLaw
from controller.laws import AdaptiveLaw, Ca50Feedback, FeedforwardLaw, Measurements
from controller.model import X_O2_AMB, ControlModel, load_model
from controller.supervisor import Ca50Input, CylinderController, Fault, LawName, Mode

X_O2_EXH = 0.08
CASE2 = {"speed_rpm": 1200.0, "p_im_bar": 2.0, "egr": 0.25, "phi": 0.7}
CASE4_OP2 = {"speed_rpm": 1500.0, "p_im_bar": 2.0, "egr": 0.5, "phi": 0.9}


@pytest.fixture(scope="module")
def model() -> ControlModel:
    return load_model(None)


def meas_at(speed_rpm: float, p_im_bar: float, egr: float, phi: float, **extra: float) -> Measurements:
    """The measurements an engine at this point sends (Eq. (1) inverted for the intake O2)."""
    x_int = X_O2_AMB - egr * (X_O2_AMB - X_O2_EXH)
    return Measurements(speed_rpm=speed_rpm, p_im_bar=p_im_bar, t_im_K=300.0, x_o2_amb=X_O2_AMB,
                        x_o2_int=x_int, x_o2_exh=X_O2_EXH, phi=phi, **extra)  # fmt: skip


def synthetic_ca50_cad(soi_cad: float, m: Measurements, bias_cad: float = 0.0) -> float:
    """The synthetic engine's CA50 (CAD aTDC): SOI + ignition delay (ms -> CAD) + burn (CAD) + bias."""
    tau_ms = 0.55 * (m.p_im_bar / 2.0) ** -0.8 * (1.0 + 0.6 * m.egr)
    burn_cad = 7.5 + 4.0 * m.phi + 3.0 * m.egr
    return soi_cad + tau_ms * 6.0 * m.speed_rpm / 1000.0 + burn_cad + bias_cad


def run_cycles(law, m: Measurements, n: int, *, ref_cad: float = 8.0, soi_cad: float = -6.0,
               plant=synthetic_ca50_cad, noise_cad: float = 0.0, seed: int = 0, start_cycle: int = 1):
    """Close the loop for ``n`` cycles (no limiter); returns (errors CAD, gains, SOIs CAD)."""
    rng = random.Random(seed)
    errors, gains, sois = [], [], []
    feedback = None
    for k in range(n):
        soi_cad = law.command(m, ref_cad, soi_cad, feedback)
        y = plant(soi_cad, m)
        errors.append(y - ref_cad)
        gains.append(getattr(law, "last_gain", None))
        sois.append(soi_cad)
        feedback = Ca50Feedback(y + rng.gauss(0.0, noise_cad) if noise_cad else y, soi_cad, start_cycle + k)
    return errors, gains, sois


def step(controller: CylinderController, m: Measurements, feedback, ref_cad: float):
    """One cycle of the supervisor with the hybrid law, fresh sensors and the last CA50 sample."""
    ca50 = Ca50Input(feedback)
    return controller.step(LawName.HYBRID, m, sensors_age_s=0.0, ca50=ca50, ca50_ref_cad=ref_cad)


def test_the_first_command_is_the_feedforward_law_of_eq_35_iterated_to_its_fixed_point(model) -> None:
    m = meas_at(**CASE2)
    hybrid = HybridLaw(model, 1, HybridConfig(iterations=10, dynamic_residual=False))
    u = hybrid.command(m, 8.0, -6.0)
    assert hybrid.predict(u, m, hybrid.x_r_mean) == pytest.approx(8.0, abs=1e-6)
    one_step = HybridLaw(model, 1, HybridConfig(iterations=1, dynamic_residual=False))
    assert one_step.command(m, 8.0, -6.0) == pytest.approx(FeedforwardLaw(model, 1).command(m, 8.0, -6.0))


def model_soi_cad(model: ControlModel, cylinder: int, m: Measurements, ref_cad: float = 8.0) -> float:
    """The model's own SOI for ``ref_cad`` at ``m`` (Eq. (35) solved to its fixed point, no offset)."""
    law = HybridLaw(model, cylinder, HybridConfig(iterations=10, dynamic_residual=False))
    return law.command(m, ref_cad, -6.0)


def test_tracking_error_contracts_by_one_minus_the_kalman_gain_per_cycle(model) -> None:
    """With fixed conditions the sample of cycle k-1 moves the offset by K e_k-1 and the SOI by
    -K e_k-1, and the engine's CA50 by that SOI change (its dCA50/dSOI is 1): e_k = (1 - K_k) e_k-1,
    the Kalman analogue of the Appendix contraction (1 - g) of Eqs. (36)-(48)."""
    law = HybridLaw(model, 1, HybridConfig(iterations=10))
    errors, gains, _ = run_cycles(law, meas_at(**CASE2), 12)
    assert abs(errors[0]) > 0.5  # the model's own error at this point
    for k in range(1, 10):
        assert errors[k] == pytest.approx((1.0 - gains[k]) * errors[k - 1], abs=1e-9)
    assert abs(errors[-1]) < 0.01


def test_a_step_of_operating_point_keeps_the_learned_offset_while_the_adaptive_law_re_learns(model) -> None:
    """An engine that burns 1.2 CAD later than the model says at the model's SOI, at both points (and
    follows SOI one-for-one): after learning it at Case 2's point, the first cycle at Case 4's second
    point is already on target."""
    hybrid = HybridLaw(model, 2)
    adaptive = AdaptiveLaw(model, 2)

    def engine(soi: float, m: Measurements) -> float:
        return 8.0 + (soi - model_soi_cad(model, 2, m)) + 1.2

    results = {}
    for name, law in (("hybrid", hybrid), ("adaptive", adaptive)):
        _, _, sois = run_cycles(law, meas_at(**CASE2), 40, plant=engine)
        errors, _, _ = run_cycles(law, meas_at(**CASE4_OP2), 3, plant=engine, soi_cad=sois[-1],
                                  start_cycle=41)  # fmt: skip
        results[name] = errors
    assert hybrid.offset_cad == pytest.approx(1.2, abs=0.01)
    assert abs(results["hybrid"][0]) < 0.02
    assert abs(results["adaptive"][0]) > 0.5


def test_on_the_synthetic_engine_a_step_of_operating_point_costs_less_than_feedforward(model) -> None:
    """The synthetic engine's error relative to the model changes between the points; the hybrid law
    starts the new point with the old offset, so its first error is the *change* of the model error,
    smaller than the feedforward law's whole error there, and it is within 0.1 CAD in 3 cycles."""
    hybrid = HybridLaw(model, 3)
    soi = run_cycles(hybrid, meas_at(**CASE2), 40)[2][-1]
    m2 = meas_at(**CASE4_OP2)
    errors, _, _ = run_cycles(hybrid, m2, 6, soi_cad=soi, start_cycle=41)
    ff_error = synthetic_ca50_cad(FeedforwardLaw(model, 3).command(m2, 8.0, soi), m2) - 8.0
    assert abs(errors[0]) < abs(ff_error)
    assert max(abs(e) for e in errors[3:]) < 0.1


def test_the_gain_falls_in_steady_state_with_a_noisy_analyser_and_rises_after_a_jump(model) -> None:
    law = HybridLaw(model, 4)
    m = meas_at(**CASE2)
    _, gains, sois = run_cycles(law, m, 150, noise_cad=0.5, seed=1)
    soi = sois[-1]
    assert gains[1] > 0.9  # the first sample: the prior (the model error) dominates
    # steady state: the Riccati gain of the random walk q0 in noise R, K = P / (P + R) with
    # P = (q0 + sqrt(q0^2 + 4 q0 R)) / 2 (0.095 for q0 = 0.05^2, R = 0.5^2), below the paper's 0.3
    q0, r = law.config.offset_walk_cad**2, 0.25
    p = (q0 + math.sqrt(q0 * q0 + 4.0 * q0 * r)) / 2.0
    k_riccati = p / (p + r)
    late = gains[-30:]
    assert 0.6 * k_riccati < sum(late) / len(late) < 1.6 * k_riccati
    assert max(late) < 0.3
    assert law.noise_variance == pytest.approx(0.25, rel=0.5)

    def worn(soi: float, mm: Measurements) -> float:  # an injector fault: +2 CAD at unchanged conditions
        return synthetic_ca50_cad(soi, mm, bias_cad=2.0)

    errors, gains_after, _ = run_cycles(law, m, 12, plant=worn, noise_cad=0.5, seed=2, soi_cad=soi,
                                        start_cycle=151)  # fmt: skip
    assert max(g for g in gains_after[1:5] if g is not None) > 0.5
    true_offset = synthetic_ca50_cad(model_soi_cad(model, 4, m), m, 2.0) - 8.0
    assert abs(law.offset_cad - true_offset) < 0.7


def test_the_gain_rises_while_the_operating_point_moves_and_no_sample_is_noisy(model) -> None:
    law = HybridLaw(model, 5)
    _, gains, sois = run_cycles(law, meas_at(**CASE2), 60)
    quiet, soi = gains[-1], sois[-1]
    feedback = None
    moving = []
    for k in range(10):  # a speed ramp of 30 rpm per cycle
        m = meas_at(**{**CASE2, "speed_rpm": 1200.0 + 30.0 * (k + 1)})
        soi = law.command(m, 8.0, soi, feedback)
        feedback = Ca50Feedback(synthetic_ca50_cad(soi, m), soi, 61 + k)
        moving.append(law.last_gain)
    assert min(moving[2:]) > quiet


def test_a_saturated_request_does_not_wind_the_offset_up(model) -> None:
    """The engine needs an SOI before the window; the supervisor limits it and the observer uses the
    applied SOI, so the offset stays the true one and the error vanishes once the target is reachable."""
    controller = CylinderController(6, model, ControllerConfig())

    def engine(soi: float, m: Measurements) -> float:
        return synthetic_ca50_cad(soi, m, bias_cad=6.0)

    m = meas_at(**CASE2)
    feedback = None
    for k in range(30):
        cmd = step(controller, m, feedback, 8.0)
        assert -12.0 <= cmd.soi_cad <= 2.0
        feedback = Ca50Feedback(engine(cmd.soi_cad, m), cmd.soi_cad, k + 3)
    assert cmd.soi_cad == -12.0 and Fault.SATURATED in cmd.faults
    true_offset = engine(model_soi_cad(model, 6, m), m) - 8.0
    assert controller.hybrid.offset_cad == pytest.approx(true_offset, abs=0.05)
    for k in range(30, 40):  # a later reference is reachable: at most the rate limit's cycles away
        cmd = step(controller, m, feedback, 13.0)
        feedback = Ca50Feedback(engine(cmd.soi_cad, m), cmd.soi_cad, k + 3)
    assert feedback.ca50_cad == pytest.approx(13.0, abs=0.05)


def test_stale_ca50_runs_the_hybrid_model_open_loop_with_its_offset_and_keeps_it(model) -> None:
    controller = CylinderController(1, model, ControllerConfig())
    m = meas_at(**CASE2)
    feedback = None
    for k in range(40):
        cmd = step(controller, m, feedback, 8.0)
        feedback = Ca50Feedback(synthetic_ca50_cad(cmd.soi_cad, m), cmd.soi_cad, k + 3)
    cmd = step(controller, m, feedback, 8.0)
    assert cmd.mode is Mode.HYBRID
    learned = controller.hybrid.offset_cad
    m2 = meas_at(**CASE4_OP2)
    for _ in range(5):  # the analyser stops; the engine moves to another point
        cmd = step(controller, m2, feedback, 8.0)
    assert cmd.mode is Mode.FF_FALLBACK and Fault.CA50_STALE in cmd.faults
    assert controller.hybrid.offset_cad == learned
    assert cmd.soi_cad == pytest.approx(model_soi_cad(model, 1, m2) - learned, abs=0.02)  # model + offset
    paper_ff = FeedforwardLaw(model, 1).command(m2, 8.0, cmd.soi_cad)
    assert abs(cmd.soi_cad - paper_ff) > 0.5 * abs(learned)
    back = Ca50Feedback(synthetic_ca50_cad(cmd.soi_cad, m2), cmd.soi_cad, 100)
    cmd = step(controller, m2, back, 8.0)
    assert cmd.mode is Mode.HYBRID
    assert controller.hybrid.offset_cad != 0.0


def test_stale_sensors_hold_the_soi_in_mode_hold(model) -> None:
    controller = CylinderController(1, model, ControllerConfig())
    m = meas_at(**CASE2)
    first = controller.step(LawName.HYBRID, m, sensors_age_s=0.0, ca50=Ca50Input(None, fresh=False))
    held = controller.step(LawName.HYBRID, m, sensors_age_s=5.0, ca50=Ca50Input(None, fresh=False))
    assert held.mode is Mode.HOLD and Fault.SENSOR_STALE in held.faults
    assert held.soi_cad == first.soi_cad


def test_ctrl_status_states_reproduce_the_prediction_with_the_offset(model) -> None:
    law = HybridLaw(model, 2, HybridConfig(iterations=10))
    m = meas_at(**CASE2)
    soi = run_cycles(law, m, 20)[2][-1]
    s = law._states_at(m, soi, law.residual(m))
    assert law.offset_cad != pytest.approx(0.0, abs=0.1)
    assert soi + s.alpha * law.x1_hat + s.beta * law.x2_hat == pytest.approx(8.0, abs=1e-3)


def test_the_dynamic_residual_is_used_only_with_exhaust_pressure_and_temperature(model) -> None:
    law = HybridLaw(model, 1)
    m = meas_at(**CASE2)
    assert law.residual(m) == law.x_r_mean
    hot = law.residual(dataclasses.replace(m, p_em_bar=2.6, t_em_K=870.0))
    assert 0.03 < hot < 0.1 and not math.isclose(hot, law.x_r_mean)
    off = HybridLaw(model, 1, HybridConfig(dynamic_residual=False))
    assert off.residual(dataclasses.replace(m, p_em_bar=2.6, t_em_K=870.0)) == off.x_r_mean


def test_a_jump_of_the_offset_does_not_pass_for_analyser_noise(model) -> None:
    """A clean analyser and a 5 CAD step of the engine at fixed conditions: the jump test raises the
    gain, the noise estimate stays at its floor (the jump sample and the difference across it are left
    out), so the error is gone within 3 cycles."""
    law = HybridLaw(model, 1)
    m = meas_at(**CASE2)
    soi = run_cycles(law, m, 40)[2][-1]

    def stepped(u: float, mm: Measurements) -> float:
        return synthetic_ca50_cad(u, mm, bias_cad=5.0)

    errors, _, _ = run_cycles(law, m, 6, plant=stepped, soi_cad=soi, start_cycle=41)
    assert errors[0] == pytest.approx(5.0, abs=0.05)
    assert max(abs(e) for e in errors[3:]) < 0.05
    assert law.noise_variance < 1.5 * law.config.noise_std_min_cad**2


def test_the_controller_file_sets_the_hybrid_law_and_checks_its_ranges(tmp_path) -> None:
    from controller.config import ConfigError, load_controller_config

    good = tmp_path / "c.yaml"
    good.write_text("law: hybrid\nhybrid: {motion_share: 0.7, dynamic_residual: false}\n", encoding="utf-8")
    config = load_controller_config(good)
    assert config.law is LawName.HYBRID
    assert config.hybrid.motion_share == 0.7 and config.hybrid.dynamic_residual is False
    bad = tmp_path / "b.yaml"
    bad.write_text("hybrid: {motion_share: 5}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"hybrid\.motion_share: expected 0\.\.2, got 5$"):
        load_controller_config(bad)
