import pytest
from conftest import CASES
from cyl_util import settled_fired as settled_engine

from emulator.plant import Engine, Targets, load_engine_config


@pytest.mark.parametrize("name", list(CASES))
def test_steady_state_at_paper_operating_points_is_plausible(name):
    n, boost, phi, egr = CASES[name]
    eng = settled_engine(n, boost, phi, egr)
    s = eng.sensors()
    assert abs(s.p_im_kpa / 100.0 - boost) < 0.02 * boost
    assert abs(s.egr_frac - egr) < 0.01
    assert s.p_em_kpa > s.p_im_kpa
    assert abs(s.t_im_K - 300.0) < 3.0
    assert 0.03 <= s.x_r <= 0.09
    r = eng.combust(1, -5.0)
    assert r.fired and 5.0 < r.imep_bar < 30.0 and 60.0 < r.p_max_bar < 220.0
    delay = r.soc_cad - r.soi_cad
    assert 1.5 <= delay <= 6.0
    assert 5.0 <= r.ca50_cad - r.soc_cad <= 16.0  # CAD; longest at high fuel (long injection) and 1500 rpm


@pytest.mark.parametrize("name", list(CASES))
def test_peak_pressure_below_200_bar_and_imep_plausible_at_ca50_8_cad_every_cylinder(name):
    eng = settled_engine(*CASES[name])
    for c in range(1, 7):
        mem = eng.snapshot()
        r = eng.combust(c, eng.soi_for_ca50(c, 8.0))
        eng.restore(mem)
        assert abs(r.truth.ca50_cad - 8.0) < 1e-6
        assert 60.0 < r.p_max_bar < 200.0
        assert 8.0 < r.imep_bar < 26.0


@pytest.mark.parametrize("name", list(CASES))
def test_soi_for_ca50_8_cad_is_inside_minus12_to_2_cad_for_every_cylinder(name):
    eng = settled_engine(*CASES[name])
    for c in range(1, 7):
        soi = eng.soi_for_ca50(c, 8.0)
        assert -11.5 < soi < 1.5


@pytest.mark.parametrize("name", list(CASES))
def test_residual_fraction_lies_in_the_papers_range_0p034_to_0p091(name):
    assert 0.034 <= settled_engine(*CASES[name]).sensors().x_r <= 0.091


def test_residual_fraction_follows_exhaust_to_intake_pressure_ratio_at_the_paper_points():
    """x_r rises with p_em/p_im at 1200 rpm (the gas exchange, not a fitted law)."""
    pts = []
    for name in ("case1_op1", "case2", "case3_op1", "case4_op1"):
        s = settled_engine(*CASES[name]).sensors()
        pts.append((s.p_em_kpa / s.p_im_kpa, s.x_r))
    pts.sort()
    assert all(b[1] > a[1] for a, b in zip(pts, pts[1:], strict=False))


def _ramp_case(egr0, egr1, settle_s=6.0):
    """Paper Cases 3/4: 1200 -> 1500 rpm with phi 0.5 -> 0.9 ramped over 0.5 s at 2.0 bar (EGR step)."""
    eng = settled_engine(1200, 2.0, 0.5, egr0)
    p_min = p_max = 2.0
    for k in range(1, 51):
        f = k / 50.0
        eng.set_targets(Targets(speed_rpm=1200 + 300 * f, charge_temp_K=300, boost_bar=2.0, phi=0.5 + 0.4 * f,
                                egr=egr1))
        eng.advance(0.01)
        p_min, p_max = min(p_min, eng.air.p_im / 1e5), max(p_max, eng.air.p_im / 1e5)
    eng.advance(settle_s)
    return eng, p_min, p_max


@pytest.mark.parametrize("egr0,egr1", [(0.25, 0.25), (0.0, 0.5)], ids=["case3", "case4"])
def test_case3_case4_speed_phi_ramp_reaches_the_op2_steady_state_within_2_pct_and_0p01_egr(egr0, egr1):
    eng, p_min, p_max = _ramp_case(egr0, egr1)
    s = eng.sensors()
    assert s.speed_rpm == 1500
    assert s.p_im_kpa / 100.0 == pytest.approx(2.0, rel=0.02)
    assert s.egr_frac == pytest.approx(egr1, abs=0.01)
    assert 1.6 < p_min and p_max < 2.4  # boost excursion during the ramp, bar


def test_motored_engine_without_fuel_stays_near_ambient_and_finite_bar():
    eng = Engine(load_engine_config())
    eng.set_targets(Targets(speed_rpm=1500, boost_bar=2.5, phi=0.9, egr=0.5))
    eng.advance(5.0)
    s = eng.sensors()
    assert 0.9 < s.p_im_kpa / 100.0 < 1.6 and s.p_em_kpa > 0.0 and s.fuel_rate_l_h == 0.0
