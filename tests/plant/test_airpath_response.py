"""Closed-loop air-path responses (paper Fig. 11 start-up, boost step, Case 4 EGR step)."""

import pytest

from emulator.plant import Engine, Targets, load_engine_config


def _trace(targets, t_end_s, dt_s=0.01, pre=None, t_switch_s=8.0, fuel_on_s=0.1):
    """Engine from ambient; fuel on after ``fuel_on_s``; ``targets`` from the start or from ``t_switch_s``."""
    eng = Engine(load_engine_config())
    eng.set_targets(pre or targets)
    out = []
    t = 0.0
    fueled = False
    while t < t_end_s - 1e-9:
        if not fueled and t >= fuel_on_s - 1e-9:
            for c in range(1, 7):
                eng.combust(c, -5.0, True)
            fueled = True
        if pre is not None and abs(t - t_switch_s) < 1e-9:
            eng.set_targets(targets)
        eng.advance(dt_s)
        t = round(t + dt_s, 6)
        out.append((t, eng.sensors()))
    return out


def _last_outside(trace, target, rel, t0=0.0):
    return max((t for t, v in trace if t > t0 and abs(v - target) > rel * target), default=t0)


@pytest.fixture(scope="module")
def startup():
    tr = _trace(Targets(speed_rpm=1200, boost_bar=1.5, phi=0.7, egr=0.25), 8.0)
    return [(t, s.p_im_kpa / 100.0) for t, s in tr], tr


def test_start_from_ambient_boost_begins_at_1_bar(startup):
    p, tr = startup
    assert p[0][1] < 1.1
    assert tr[0][1].turbo_rpm == pytest.approx(5236.0 * 60.0 / (2.0 * 3.141592653589793), rel=0.05)


def test_start_from_ambient_boost_overshoots_1p5_bar_target_to_1p9_2p3_bar_near_1p3_s(startup):
    p, _ = startup
    t_pk, p_pk = max(p, key=lambda x: x[1])
    assert 1.9 <= p_pk <= 2.3  # paper Fig. 11: 2.2 bar at 1.3 s (start-up mode of the boost loop)
    assert 0.9 <= t_pk <= 1.6


def test_start_up_mode_ends_when_the_boost_first_reaches_its_target(startup):
    p, tr = startup
    eng = Engine(load_engine_config())
    eng.set_targets(Targets(speed_rpm=1200, boost_bar=1.5, phi=0.7, egr=0.25))
    for c in range(1, 7):
        eng.combust(c, -5.0, True)
    eng.advance(0.2)
    assert eng.air.startup
    while eng.air.p_im < 1.5e5:
        eng.advance(0.01)
    eng.advance(0.01)
    assert not eng.air.startup


def test_start_from_ambient_boost_undershoots_after_the_peak_then_settles_within_2_pct_by_7_s(startup):
    p, _ = startup
    t_pk = max(p, key=lambda x: x[1])[0]
    assert min(v for t, v in p if t > t_pk) < 1.5  # oscillates: swings below the target after the peak
    assert _last_outside(p, 1.5, 0.02) <= 7.0


def test_boost_step_1p5_to_2p5_bar_settles_within_2_pct_in_3p5_s():
    tr = _trace(Targets(speed_rpm=1200, boost_bar=2.5, phi=0.7, egr=0.25), 13.0,
                pre=Targets(speed_rpm=1200, boost_bar=1.5, phi=0.7, egr=0.25))
    p = [(t, s.p_im_kpa / 100.0) for t, s in tr]
    assert _last_outside(p, 2.5, 0.02, t0=8.0) - 8.0 <= 3.5
    assert max(v for t, v in p if t > 8.0) < 2.5 * 1.1


@pytest.fixture(scope="module")
def egr_step():
    base = Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.0)
    return _trace(Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.5), 13.0, pre=base)


def test_egr_step_0_to_50_pct_reaches_90_pct_of_step_in_0p5_to_1p0_s(egr_step):
    t90 = next(t for t, s in egr_step if t > 8.0 and s.egr_frac >= 0.45)
    assert 0.5 <= t90 - 8.0 <= 1.0


def test_egr_step_0_to_50_pct_keeps_boost_within_12_pct_and_settles(egr_step):
    after = [(t, s) for t, s in egr_step if t > 8.0]
    assert max(abs(s.p_im_kpa / 100.0 - 2.0) for t, s in after) < 0.12 * 2.0
    t_end, s_end = after[-1]
    assert s_end.egr_frac == pytest.approx(0.5, abs=0.01)
    assert s_end.p_im_kpa / 100.0 == pytest.approx(2.0, rel=0.02)


def test_egr_needs_exhaust_pressure_above_intake_pressure_during_the_egr_step(egr_step):
    for t, s in egr_step:
        if t > 8.2 and s.egr_frac > 0.05:
            assert s.p_em_kpa > s.p_im_kpa
