import pytest
from conftest import CASES, settled_engine


@pytest.mark.parametrize("name", list(CASES))
def test_steady_state_at_paper_operating_points_is_plausible(name):
    n, boost, phi, egr = CASES[name]
    eng = settled_engine(n, boost, phi, egr)
    s = eng.sensors()
    assert abs(s.p_im_kpa / 100.0 - boost) < 0.03 * boost
    assert abs(s.egr_frac - egr) < 0.02
    assert abs(s.t_im_K - 300.0) < 3.0
    assert 0.03 <= s.x_r <= 0.09
    r = eng.combust(1, -5.0)
    assert r.fired and 5.0 < r.imep_bar < 30.0 and 60.0 < r.p_max_bar < 220.0
    delay = r.soc_cad - r.soi_cad
    assert 1.5 <= delay <= 5.0
    assert 5.0 <= r.ca50_cad - r.soc_cad <= 12.0


@pytest.mark.parametrize("name", list(CASES))
def test_soi_for_ca50_8_cad_is_inside_minus10_to_0_cad_for_every_cylinder(name):
    eng = settled_engine(*CASES[name])
    for c in range(1, 7):
        soi = eng.soi_for_ca50(c, 8.0)
        assert -9.5 < soi < -0.5


def test_residual_fraction_falls_from_case4_op1_to_op2_like_the_paper():
    xr1 = settled_engine(*CASES["case4_op1"]).sensors().x_r
    xr2 = settled_engine(*CASES["case4_op2"]).sensors().x_r
    assert xr1 == pytest.approx(0.0721, abs=0.006)
    assert xr2 == pytest.approx(0.0415, abs=0.006)
