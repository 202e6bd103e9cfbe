"""Intake EGR distribution: transport delay to each runner, maldistribution vs flow and momentum ratio."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import CASES, settled_engine

from emulator.plant import Targets
from emulator.plant.config import PlantConfigError, parse_engine_config
from emulator.plant.intake_mixing import IntakeMixing

H = 1e-4


def _mix(cfg):
    return IntakeMixing(cfg.intake_mixing, cfg.geometry.n_cyl, cfg.airpath.R_a)


def _flows(cfg, W_ei=0.25, x=0.25):
    return dict(p_im=2.0e5, T_im=300.0, W_c=(1.0 - x) * W_ei, W_egr=x * W_ei, W_ei=W_ei, W_t=0.2, T_em=700.0,
                X_Oim=0.19, X_Oem=0.1, T_cac=300.0, T_egr=330.0)


@pytest.mark.parametrize("w_ei", [0.15, 0.30])
def test_each_runner_sees_an_egr_step_after_its_plug_volume_over_the_intake_volume_flow_ms(cfg, w_ei):
    m = _mix(cfg)
    f = _flows(cfg, W_ei=w_ei)
    for _ in range(5000):
        m.step(H, x_mz=0.0, **f)
    seen = [None] * 6
    for k in range(1, 5000):
        m.step(H, x_mz=0.5, **f)
        for i in range(6):
            if seen[i] is None and m.runner_egr(i) > 0.25:
                seen[i] = k * H
    Q = w_ei * cfg.airpath.R_a * f["T_im"] / f["p_im"]
    for i in range(6):
        assert seen[i] == pytest.approx(m.v_eq[i] / Q, abs=2 * H)
    assert 0.01 < min(seen) and max(seen) < 0.3  # tens to ~100 ms


def test_runners_nearer_the_egr_inlet_see_the_case4_egr_step_first():
    eng = settled_engine(1500, 2.0, 0.9, 0.0)
    eng.set_targets(Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.5))
    first = [None] * 6
    t = 0.0
    while t < 2.0 and None in first:
        eng.advance(0.005)
        t += 0.005
        for c in range(1, 7):
            if first[c - 1] is None and eng._runner_egr(c) > 0.02:
                first[c - 1] = t
    pos = eng.cfg.intake_mixing.runner_position
    order = [first[c - 1] for c in sorted(range(1, 7), key=lambda c: pos[c - 1])]
    assert order == sorted(order) and order[-1] - order[0] >= 0.05


@pytest.mark.parametrize("name", ["case1_op1", "case2", "case3_op2", "case4_op2"])
def test_steady_state_runner_mean_equals_the_manifold_egr_fraction(name):
    eng = settled_engine(*CASES[name])
    egr = [eng._runner_egr(c) for c in range(1, 7)]
    assert np.mean(egr) == pytest.approx(eng.air.x_egr, abs=2e-3)
    assert eng.air.x_mz == pytest.approx(eng.air.x_egr, abs=2e-3)


def test_runner_egr_differs_between_cylinders_by_5_to_15_pct_at_case4_50_pct_egr():
    eng = settled_engine(*CASES["case4_op2"])
    egr = np.array([eng._runner_egr(c) for c in range(1, 7)])
    rel = egr / egr.mean() - 1.0
    assert 0.05 <= np.max(np.abs(rel)) <= 0.15
    assert np.ptp(egr) > 0.03  # EGR fraction points between the richest and the leanest runner


def test_near_inlet_stratification_grows_as_the_intake_flow_falls(cfg):
    m = _mix(cfg)
    lo, _ = m.amplitudes(0.05, 0.2, 0.05, 300.0, 330.0)
    hi, _ = m.amplitudes(0.20, 0.2, 0.05, 300.0, 330.0)
    assert lo > hi > 0.0
    assert lo / hi == pytest.approx(4.0**cfg.intake_mixing.near_flow_exp, rel=1e-6)


def test_runner_spread_at_25_pct_egr_grows_when_the_intake_flow_halves(cfg):
    spreads = []
    for w in (0.30, 0.15):
        m = _mix(cfg)
        for _ in range(3000):
            m.step(H, x_mz=0.25, **_flows(cfg, W_ei=w))
        spreads.append(np.ptp([m.runner_egr(i) for i in range(6)]))
    assert spreads[1] > spreads[0] + 0.003


def test_jet_maldistribution_vanishes_at_the_optimal_momentum_ratio_and_flips_sign_across_it(cfg):
    m = _mix(cfg)
    mc = cfg.intake_mixing
    ar4 = (mc.air_duct_diameter_m / mc.egr_inlet_diameter_m) ** 4

    def a_jet(J):
        r = math.sqrt(J / ar4)  # W_egr / W_c for this J at equal temperatures
        return m.amplitudes(0.1, 0.2, 0.2 * r, 300.0, 300.0)[1]

    assert a_jet(mc.jet_J_opt) == pytest.approx(0.0, abs=1e-12)
    assert a_jet(mc.jet_J_opt / 5.0) < -0.5 * mc.jet_amp  # under-penetration: jet-side runners richer
    assert a_jet(mc.jet_J_opt * 5.0) > 0.5 * mc.jet_amp  # over-penetration: far-side runners richer
    assert abs(a_jet(mc.jet_J_opt * 1.5)) < abs(a_jet(mc.jet_J_opt * 3.0))


def test_runner_pattern_changes_between_25_and_50_pct_egr_momentum_ratio():
    e25 = settled_engine(1500, 2.0, 0.9, 0.25)
    e50 = settled_engine(1500, 2.0, 0.9, 0.5)
    r25 = np.array([e25._runner_egr(c) for c in range(1, 7)]) / e25.air.x_egr - 1.0
    r50 = np.array([e50._runner_egr(c) for c in range(1, 7)]) / e50.air.x_egr - 1.0
    assert np.corrcoef(r25, r50)[0, 1] < 0.5  # not a fixed relative offset


def test_runner_spread_during_the_case4_step_exceeds_its_steady_state_spread():
    eng = settled_engine(1500, 2.0, 0.9, 0.0)
    eng.set_targets(Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.5))
    peak = 0.0
    for _ in range(200):
        eng.advance(0.005)
        egr = [eng._runner_egr(c) for c in range(1, 7)]
        peak = max(peak, max(egr) - min(egr))
    eng.advance(6.0)
    egr = [eng._runner_egr(c) for c in range(1, 7)]
    assert peak > 1.2 * (max(egr) - min(egr))  # near runners get the new EGR first


def test_runner_egr_is_read_without_advancing_the_mixing_state():
    eng = settled_engine(1200, 2.0, 0.7, 0.25, t_s=1.0)
    v = [eng._runner_egr(c) for c in range(1, 7)]
    assert [eng._runner_egr(c) for c in range(1, 7)] == v


def test_jet_pattern_must_have_zero_mean(cfg):
    bad = dataclasses.replace(cfg, intake_mixing=dataclasses.replace(
        cfg.intake_mixing, jet_pattern=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    with pytest.raises(PlantConfigError, match="intake_mixing.jet_pattern: expected zero mean"):
        parse_engine_config(dataclasses.asdict(bad))


@pytest.mark.parametrize("w_c", [0.0, 1e-12, 0.05, 0.2])
def test_the_jet_amplitude_stored_by_step_is_the_one_amplitudes_gives_even_with_no_fresh_air_flow(cfg, w_c):
    """The compressor map returns W_c = 0 off its map; EGR still flowing must not divide by zero, and
    the amplitudes step() stores are amplitudes()' (the J -> inf limit, +jet_amp)."""
    m = _mix(cfg)
    f = dict(_flows(cfg), W_c=w_c)
    m.step(H, x_mz=0.3, **f)
    _, a_near, a_jet = m.history()[1][-1]
    ref = m.amplitudes(m.Q, f["W_c"], f["W_egr"], f["T_cac"], f["T_egr"])
    assert (a_near, a_jet) == ref  # one function serves both
    assert 0.0 <= m.runner_egr(0) <= 0.95
    if w_c == 0.0:
        assert a_jet == cfg.intake_mixing.jet_amp
