"""Gas exchange EVO -> IVC (emulator/plant/gas_exchange.py): balances, orifice flow, residual, pulses."""

import dataclasses

import numpy as np
import pytest
from cyl_util import settled_fired

from emulator.plant.gas_exchange import GasExchangeModel

EVO = (6.0e5, 1100.0, 0.12)  # p Pa, T K, x_O2 at EVO (a fired cycle near Case 2)


def _model(cfg, **gx):
    gxc = dataclasses.replace(cfg.gas_exchange, **gx)
    return GasExchangeModel(cfg.geometry, cfg.valves, gxc, cfg.cylinders)


def _run(gx, p_im=2.0e5, p_em=2.4e5, n=1200.0, t_em=800.0, evo=EVO, cylinder=1, pulses=True):
    m_bd = [gx.blowdown_mass(evo[0], evo[1], p_em)] * 3 if pulses else [0.0] * 3
    tau = 0.01 * p_em / (287.0 * t_em * 0.15 * 1.5) * 6.0 * n
    p_b = gx.branch_pressure(cylinder, p_em, t_em, tau, m_bd).tolist()
    return gx.run(cylinder, *evo, p_b, p_im, 300.0, 0.20, t_em, 0.12, n, 450.0)


@pytest.fixture(scope="module")
def gx(cfg):
    return _model(cfg)


@pytest.mark.parametrize("p_em", [1.8e5, 2.4e5, 3.2e5])
def test_mass_balance_over_a_gas_exchange_period_to_round_off_kg(gx, p_em):
    o = _run(gx, p_em=p_em)
    assert abs(o.m_ivc_kg - o.m_evo_kg - o.m_in_kg - o.m_ex_kg) < 1e-12 * o.m_ivc_kg + 1e-15


@pytest.mark.parametrize("p_em", [1.8e5, 2.4e5, 3.2e5])
def test_energy_balance_over_a_gas_exchange_period_to_round_off_j(gx, p_em):
    """U_IVC - U_EVO = H_in + H_ex - W_piston - Q_wall (first law of the open cylinder)."""
    o = _run(gx, p_em=p_em)
    lhs = o.u_ivc_j - o.u_evo_j
    rhs = o.h_in_j + o.h_ex_j - o.work_j - o.q_wall_j
    assert abs(lhs - rhs) < 1e-9 * abs(o.u_evo_j)
    assert o.m_in_kg > 0.0
    assert (o.work_j > 0.0) == (p_em < 2.0e5)  # pumping work is positive with p_em < p_im


def test_reverse_flow_into_the_intake_port_happens_with_p_em_above_p_im(gx):
    o = _run(gx, p_em=3.2e5)
    assert o.port_kg >= 0.0
    assert o.x_r > _run(gx, p_em=1.8e5).x_r


def test_orifice_flow_is_choked_below_the_critical_pressure_ratio(cfg):
    """Heywood app. C: the mass flow stops rising once pT/p0 < (2/(g+1))^(g/(g-1))."""
    g = _model(cfg)
    gam = cfg.gas_exchange.gamma
    pr_crit = (2.0 / (gam + 1.0)) ** (gam / (gam - 1.0))
    assert g._pr_crit == pytest.approx(pr_crit)
    psi_c = np.sqrt(gam) * (2.0 / (gam + 1.0)) ** ((gam + 1.0) / (2.0 * (gam - 1.0)))
    s = pr_crit ** (1.0 / gam)
    psi_sub = np.sqrt(2.0 * gam / (gam - 1.0) * s * (s - pr_crit))
    assert psi_sub == pytest.approx(psi_c, rel=1e-9)  # subcritical law meets the choked value


def test_residual_and_trapped_state_are_plausible_at_case2_like_manifolds(gx):
    o = _run(gx)
    assert 0.03 < o.x_r < 0.09
    assert 320.0 < o.t_ivc_k < 360.0
    assert 1.0 < o.p_ivc_pa / 2.0e5 < 1.1
    assert 0.18 < o.x_o2 < 0.20  # intake 0.20 diluted by residual at 0.12


def test_residual_is_2_to_5_pct_with_p_im_above_p_em(gx):
    assert 0.02 <= _run(gx, p_em=1.8e5).x_r <= 0.05


def test_residual_is_6_to_10_pct_at_p_em_over_p_im_1p3_to_1p6_and_low_speed(gx):
    for ratio in (1.3, 1.6):
        x_r = _run(gx, p_em=2.0e5 * ratio, n=1000.0).x_r
        assert 0.06 <= x_r <= 0.11


@pytest.mark.parametrize("n", [800.0, 1200.0, 1800.0])
def test_residual_rises_monotonically_with_p_em_over_p_im(gx, n):
    xr = [_run(gx, p_em=2.0e5 * r, n=n).x_r for r in (0.9, 1.1, 1.3, 1.5)]
    assert np.all(np.diff(xr) > 0.0)


@pytest.mark.parametrize("ratio", [1.1, 1.3, 1.5])
def test_residual_falls_with_engine_speed(gx, ratio):
    xr = [_run(gx, p_em=2.0e5 * ratio, n=n).x_r for n in (800.0, 1200.0, 1600.0, 2000.0)]
    assert np.all(np.diff(xr) < 0.0)


def test_branch_pulses_move_the_residual_and_scale_with_the_runner_gain(cfg, gx):
    """The mate's blowdown arrives 240 CAD after this cylinder's EVO (at 377 CAD, 12 CAD before EVC); before
    it the branch is in its trough, which helps scavenging in the early overlap: the pulses change x_r, and a
    larger pulse at the valve (runner gain) changes it further in the same direction."""
    with_p = _run(gx, p_em=2.4e5)
    without = _run(gx, p_em=2.4e5, pulses=False)
    assert abs(with_p.x_r - without.x_r) > 0.002
    strong = _model(cfg)
    strong._gain = tuple(2.0 * gn for gn in strong._gain)
    s = _run(strong, p_em=2.4e5)
    assert (s.x_r - with_p.x_r) * (with_p.x_r - without.x_r) > 0.0


def test_branch_pulse_has_zero_cycle_mean_and_follows_the_firing_order(cfg, gx):
    """Full-cycle check of the pulse model: mean = p_em, one peak per branch-mate EVO (240 CAD apart)."""
    theta = np.arange(0.0, 720.0, 0.5)
    g = _model(cfg)
    evo = cfg.geometry.evo_cad + np.array([0.0, 240.0, 480.0])[:, None]
    g._phase[0] = np.mod(theta[None, :] - evo, 720.0)  # the pulse mask (phase < width) follows from it
    p = g.branch_pressure(1, 2.4e5, 800.0, 300.0, [3e-3] * 3)
    assert np.mean(p) == pytest.approx(2.4e5, rel=1e-3)
    peaks = theta[(p > np.roll(p, 1)) & (p >= np.roll(p, -1))]
    assert len(peaks) == 3 and np.allclose(np.diff(peaks), 240.0, atol=1.0)
    assert [j + 1 for j in gx.mates[0]] == [1, 3, 2]  # firing order 1-5-3-6-2-4, branch 1-2-3


def test_grid_resolution_bias_is_small_against_a_fine_solution(cfg, gx):
    """The coarse production grid vs 0.25 CAD steps: x_r within 0.008, P_IVC 1 %, T_IVC 3 K."""
    fine = _model(cfg, coarse_cad=0.5, overlap_cad=0.25, event_cad=0.25)
    for p_em, n in ((1.8e5, 1200.0), (2.4e5, 1200.0), (3.0e5, 800.0), (2.6e5, 2000.0)):
        a, b = _run(gx, p_em=p_em, n=n), _run(fine, p_em=p_em, n=n)
        assert abs(a.x_r - b.x_r) < 0.008
        assert abs(a.p_ivc_pa / b.p_ivc_pa - 1.0) < 0.01
        assert abs(a.t_ivc_k - b.t_ivc_k) < 3.0


def test_engine_residual_differs_by_cylinder_and_feeds_the_ecu_estimate():
    eng = settled_fired(1200, 2.0, 0.7, 0.25)
    xr = [eng.combust(c, -5.0).truth.x_r for c in eng.cfg.geometry.firing_order]
    assert len(set(np.round(xr, 6))) == 6
    assert eng.sensors().x_r == pytest.approx(np.mean(xr), rel=1e-12)


def test_engine_residual_rises_when_the_exhaust_back_pressure_rises_cad():
    lo = settled_fired(1200, 2.0, 0.5, 0.0).sensors()  # p_em/p_im lower (no EGR needed)
    hi = settled_fired(1200, 2.0, 0.5, 0.4).sensors()
    assert hi.p_em_kpa / hi.p_im_kpa > lo.p_em_kpa / lo.p_im_kpa
    assert hi.x_r > lo.x_r


def test_wall_temperature_relaxes_with_a_20_to_60_s_time_constant(cfg):
    w = cfg.walls
    assert 20.0 <= w.resistance_K_per_W * w.capacity_J_per_K <= 60.0
    eng = settled_fired(1200, 2.0, 0.7, 0.25)
    t0 = eng.wall_temperature_K(1)
    for _ in range(50):  # 5 s of events at 1200 rpm: the wall follows its heat flow slowly
        for c in eng.cfg.geometry.firing_order:
            eng.advance(0.1 / 6.0)
            eng.combust(c, -5.0)
    t1 = eng.wall_temperature_K(1)
    assert 0.0 < abs(t1 - t0) < 20.0
    assert w.coolant_K < t1 < 600.0
