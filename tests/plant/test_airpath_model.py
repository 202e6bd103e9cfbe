"""Wahlstrom-Eriksson air-path model: open-loop reference point, dynamics, integrator, reachability."""

import dataclasses
import math

import pytest

from emulator.plant import load_engine_config
from emulator.plant.airpath import AirPath
from emulator.plant.airpath_control import steady_state_inverse

# the emulator's documented changes against the published 13 L parameter set
WE_UNSCALED = dict(V_d=0.01274, egr_area_scale=1.0, vgt_area_scale=1.0, u_vgt_min_pct=20.0, R_t=0.04,
                   eta_tmmax=0.818)


def _open_loop(h_s=None, vgt_pct=75.0, egr_pct=80.0, fuel_mg=110.0, rpm=1500.0, t_s=15.0, unscaled=True):
    cfg = load_engine_config()
    kw = dict(WE_UNSCALED) if unscaled else {}
    if h_s is not None:
        kw["substep_s"] = h_s
    a = AirPath(dataclasses.replace(cfg.airpath, **kw), cfg.charge_temp, cfg.airpath_control, 6)
    a.n_e, a.T_target, a.fuel_mg = rpm, 300.62, fuel_mg
    a.vgt_open_loop_pct, a.egr_open_loop_pct = vgt_pct, egr_pct
    a.advance(t_s)
    return a


@pytest.fixture(scope="module")
def ref_point():
    return _open_loop()


def test_reference_steady_state_1500rpm_110mg_egr80_vgt75_pressures_bar(ref_point):
    assert ref_point.p_im / 1e5 == pytest.approx(1.50, rel=0.03)
    assert ref_point.p_em / 1e5 == pytest.approx(1.54, rel=0.03)


def test_reference_steady_state_compressor_flow_kg_s_and_egr_fraction(ref_point):
    assert ref_point.out.W_c == pytest.approx(0.244, rel=0.05)
    assert ref_point.out.x_egr == pytest.approx(0.054, abs=0.015)


def test_reference_steady_state_turbo_krpm_lambda_and_exhaust_temp_K(ref_point):
    assert ref_point.w_t * 60.0 / (2.0 * math.pi) / 1e3 == pytest.approx(59.8, rel=0.03)
    assert ref_point.out.lambda_o == pytest.approx(2.09, rel=0.03)
    assert ref_point.out.T_em == pytest.approx(730.0, abs=15.0)
    assert ref_point.torque_Nm() == pytest.approx(793.0, rel=0.05)


def test_open_loop_steady_state_moves_less_than_0p5_pct_from_0p2ms_to_5ms_substep(ref_point):
    fine = _open_loop(h_s=0.0002)
    for name in ("p_im", "p_em", "w_t"):
        assert getattr(ref_point, name) == pytest.approx(getattr(fine, name), rel=0.005)
    assert ref_point.out.W_c == pytest.approx(fine.out.W_c, rel=0.005)
    assert ref_point.out.x_egr == pytest.approx(fine.out.x_egr, rel=0.005)


def test_closed_loop_actuators_move_less_than_0p5_pct_from_0p2ms_to_5ms_substep():
    cfg = load_engine_config()
    res = []
    for h in (0.005, 0.0002):
        a = AirPath(dataclasses.replace(cfg.airpath, substep_s=h), cfg.charge_temp, cfg.airpath_control, 6)
        a.n_e, a.phi, a.boost_Pa, a.egr_target, a.T_target = 1500.0, 0.9, 2.0e5, 0.5, 300.0
        a.advance(8.0)
        res.append(a)
    coarse, fine = res
    assert coarse.out.u_vgt_pct == pytest.approx(fine.out.u_vgt_pct, rel=0.005)
    assert coarse.out.u_egr_pct == pytest.approx(fine.out.u_egr_pct, rel=0.005)
    assert coarse.p_em == pytest.approx(fine.p_em, rel=0.005)


def test_vgt_step_75_to_65_pct_compressor_flow_dips_then_settles_higher_non_minimum_phase():
    a = _open_loop()
    w0 = a.out.W_c
    a.vgt_open_loop_pct = 65.0
    trace = []
    for _ in range(1000):
        a.advance(0.005)
        trace.append(a.out.W_c)
    assert min(trace[:100]) < w0 - 0.002  # dips first ...
    assert trace[-1] > w0 + 0.002  # ... then ends higher


def test_egr_flows_only_while_exhaust_pressure_exceeds_intake_pressure(ref_point):
    a = _open_loop(vgt_pct=100.0, egr_pct=80.0, fuel_mg=30.0, t_s=10.0)
    assert a.p_em > a.p_im or a.out.W_egr == 0.0
    assert ref_point.p_em > ref_point.p_im and ref_point.out.W_egr > 0.0


@pytest.mark.parametrize("rpm", [1200.0, 1500.0])
def test_all_targets_1p5_to_2p5_bar_phi_0p5_to_0p9_egr_0_to_50_pct_are_reachable_statically(rpm):
    p = load_engine_config().airpath
    for boost in (1.5, 2.0, 2.5):
        for phi in (0.5, 0.7, 0.9):
            for egr in (0.0, 0.25, 0.5):
                sp = steady_state_inverse(p, rpm, phi, boost * 1e5, egr, 300.0)
                assert sp.reachable, (rpm, boost, phi, egr, sp)
                if egr > 0.0:
                    assert sp.p_em_Pa > boost * 1e5


def test_fuel_is_zero_while_unfuelled_and_states_stay_finite_and_positive():
    cfg = load_engine_config()
    a = AirPath(cfg.airpath, cfg.charge_temp, cfg.airpath_control, 6)
    a.n_e, a.phi, a.boost_Pa, a.egr_target, a.fuel_frac = 1200.0, 0.7, 2.5e5, 0.5, 0.0
    for _ in range(300):
        a.advance(0.01)
        assert a.out.W_f == 0.0
        assert a.p_im > 0.0 and a.p_em > 0.0 and a.w_t > 0.0
        assert all(math.isfinite(v) for v in (a.p_im, a.p_em, a.X_Oim, a.X_Oem, a.T_im, a.out.W_c))


@pytest.mark.parametrize("rpm", [1200.0, 1500.0])
def test_closed_loop_reaches_every_target_1p5_to_2p5_bar_phi_0p5_to_0p9_egr_0_to_50_pct_in_15_s(rpm):
    cfg = load_engine_config()
    misses = []
    for boost in (1.5, 2.0, 2.5):
        for phi in (0.5, 0.7, 0.9):
            for egr in (0.0, 0.25, 0.5):
                a = AirPath(cfg.airpath, cfg.charge_temp, cfg.airpath_control, 6)
                a.n_e, a.phi, a.boost_Pa, a.egr_target, a.T_target = rpm, phi, boost * 1e5, egr, 300.0
                a.advance(15.0)
                if not (abs(a.p_im / 1e5 - boost) < 0.02 * boost and abs(a.x_egr - egr) < 0.01):
                    misses.append((boost, phi, egr, a.p_im / 1e5, a.x_egr))
    assert not misses


def _engine_at(rpm, boost, phi, egr, t_s=8.0):
    from emulator.plant import Engine, Targets

    eng = Engine(load_engine_config())
    eng.set_targets(Targets(speed_rpm=rpm, charge_temp_K=300.0, boost_bar=boost, phi=phi, egr=egr))
    for c in range(1, 7):
        eng.combust(c, -5.0, True)
    eng.advance(t_s)
    return eng


def test_cac_core_follows_a_coolant_step_with_time_constant_c_over_gas_plus_coolant_conductance_s():
    cfg = load_engine_config()
    ct = dataclasses.replace(cfg.charge_temp, coolant_tau_s=1e-4, trim_kp=0.0, trim_gain_per_s=0.0)
    a = AirPath(cfg.airpath, ct, cfg.airpath_control, 6)
    a.n_e, a.T_target, a.fuel_mg = 1500.0, 300.0, 110.0
    a.vgt_open_loop_pct, a.egr_open_loop_pct = 75.0, 0.0  # no EGR: T_mix is the CAC outlet
    a.advance(30.0)
    core0 = a.T_core
    a.T_target = 290.0  # the static inverse steps the (now lag-free) coolant temperature down
    tr = []
    for _ in range(3000):
        a.advance(0.005)
        tr.append(a.T_core)
    G = ct.cac_gas_eff * a.out.W_c * cfg.airpath.c_pa
    tau = ct.cac_core_J_per_K / (G + ct.cac_coolant_W_per_K)
    assert 1.0 < tau < 4.0  # core time constant, s
    t63 = next(k * 0.005 for k, c in enumerate(tr, 1) if c <= core0 + 0.632 * (tr[-1] - core0))
    assert t63 == pytest.approx(tau, rel=0.05)
    assert a.T_im == pytest.approx(290.0, abs=0.3)  # the steady mixing law inverts exactly


def test_intake_temperature_is_held_at_the_target_in_steady_state_K():
    eng = _engine_at(1500, 2.0, 0.9, 0.5, t_s=15.0)
    assert eng.air.T_im == pytest.approx(300.0, abs=1.0)
    assert eng.air.T_cac < eng.air.T_im < eng.air.T_egr  # cooled air + warmer cooled EGR mix to the target


def test_intake_temperature_rises_then_returns_to_target_after_the_case4_egr_step_K():
    from emulator.plant import Targets

    eng = _engine_at(1500, 2.0, 0.9, 0.0, t_s=15.0)
    eng.set_targets(Targets(speed_rpm=1500, charge_temp_K=300.0, boost_bar=2.0, phi=0.9, egr=0.5))
    tr = []
    for _ in range(1000):
        eng.advance(0.01)
        tr.append(eng.air.T_im)
    assert 2.0 < max(tr) - 300.0 < 10.0  # warm EGR arrives faster than the coolant and CAC core respond
    assert abs(tr[-1] - 300.0) < 1.5  # back near the target within 10 s


def test_compressor_map_is_one_function_for_integrator_and_static_inverse():
    import emulator.plant._air_kernels as kernels
    from emulator.plant.airpath_control import compressor, compressor_constants, compressor_map

    p = load_engine_config().airpath
    assert kernels.compressor_map is compressor_map  # the compiled substep loop calls this one
    w, eta, _pc = compressor_map(8000.0, 1.8, compressor_constants(p))
    assert (w, eta) == compressor(p, 8000.0, 1.8)
    assert 0.05 < w < 0.6 and 0.2 <= eta < 0.8
