"""Sensor dynamics: each reading lags the true value by its configured time constant and transport delay."""

import dataclasses
import math

import pytest
from conftest import settled_engine

from emulator.plant import Engine, SensorBias, Targets, load_engine_config
from emulator.plant.sensors import SensorModels

H = 1e-4  # fine substep for the sensor-only tests, s


def _true(p, **kw):
    """True values of one substep (defaults: 2 bar, 300 K, 0.25 kg/s, 25 % EGR)."""
    v = dict(p_im=2.0e5, T_im=300.0, W_c=0.19, W_egr=0.06, W_ei=0.25, W_t=0.2, T_em=700.0, X_Oim=0.19,
             X_Oem=0.1, x_mz=0.25, T_cac=300.0, T_egr=330.0)
    v.update(kw)
    return v


def _settle(sm, v, t_s=2.0):
    for _ in range(round(t_s / H)):
        sm.step(H, **v)


def _t_cross(sm, v, attr, lo, hi, frac, t_max_s):
    """Time (s) for ``attr`` to pass ``frac`` of the way from ``lo`` to ``hi`` after switching to ``v``."""
    target = lo + frac * (hi - lo)
    for k in range(1, round(t_max_s / H) + 1):
        sm.step(H, **v)
        if (getattr(sm, attr) - target) * (hi - lo) >= 0.0:
            return k * H
    return math.inf


@pytest.fixture
def sm(cfg):
    return SensorModels(cfg.sensors, cfg.airpath, H)


def test_maf_reading_reaches_63_pct_of_a_flow_step_at_its_15_ms_time_constant(sm, cfg):
    _settle(sm, _true(cfg, W_c=0.10), 0.2)
    t63 = _t_cross(sm, _true(cfg, W_c=0.20), "maf_kg_s", 0.10, 0.20, 1.0 - math.exp(-1.0), 0.2)
    assert t63 == pytest.approx(cfg.sensors.maf_tau_s, abs=2 * H)


def test_map_reading_follows_the_element_lag_in_series_with_the_10_ms_ecu_filter_kpa(sm, cfg):
    _settle(sm, _true(cfg, p_im=1.5e5), 0.3)
    t1, t2 = cfg.sensors.map_tau_s, cfg.sensors.map_ecu_filter_s
    for k in range(1, round(0.05 / H) + 1):
        sm.step(H, **_true(cfg, p_im=2.5e5))
        t = k * H
        y = 1.0 - (t1 * math.exp(-t / t1) - t2 * math.exp(-t / t2)) / (t1 - t2)  # two first-order lags
        assert (sm.map_Pa - 1.5e5) / 1e5 == pytest.approx(y, abs=0.01)


def test_intake_thermocouple_reaches_63_pct_at_its_time_constant_which_falls_with_flow_s(sm, cfg):
    s = cfg.sensors
    taus = []
    for w in (0.125, 0.5):
        m = SensorModels(s, cfg.airpath, H)
        _settle(m, _true(cfg, W_ei=w, T_im=300.0), 0.01)
        m.tim_K = 300.0
        t63 = _t_cross(m, _true(cfg, W_ei=w, T_im=310.0), "tim_K", 300.0, 310.0, 1.0 - math.exp(-1.0), 10.0)
        tau = s.tim_tau_ref_s * (s.tim_ref_flow_kg_s / w) ** s.tim_flow_exp
        assert t63 == pytest.approx(tau, rel=0.01)
        taus.append(t63)
    assert taus[0] / taus[1] == pytest.approx(4.0**s.tim_flow_exp, rel=0.01)  # 4x the flow: tau / 2
    assert all(1.0 <= t <= 5.0 for t in taus)


@pytest.mark.parametrize("w_ei", [0.15, 0.30])
def test_intake_o2_reading_reaches_63_pct_at_transport_delay_plus_t63_ms(cfg, w_ei):
    sm = SensorModels(cfg.sensors, cfg.airpath, H)
    v0 = _true(cfg, W_ei=w_ei, X_Oim=0.2314)
    _settle(sm, v0, 3.0)
    Q = w_ei * cfg.airpath.R_a * v0["T_im"] / v0["p_im"]
    delay = cfg.sensors.o2_im_transport_m3 / Q
    t63 = _t_cross(sm, _true(cfg, W_ei=w_ei, X_Oim=0.15), "o2_im", 0.2314, 0.15, 1.0 - math.exp(-1.0), 1.0)
    assert t63 == pytest.approx(delay + cfg.sensors.o2_im_t63_s, abs=3 * H)
    assert 0.01 <= delay <= 0.06  # tens of ms


def test_intake_o2_transport_delay_halves_when_the_intake_flow_doubles_ms(cfg):
    delays = []
    for w in (0.15, 0.30):
        sm = SensorModels(cfg.sensors, cfg.airpath, H)
        _settle(sm, _true(cfg, W_ei=w, X_Oim=0.2314), 0.5)
        t_first = _t_cross(sm, _true(cfg, W_ei=w, X_Oim=0.15), "o2_im", 0.2314, 0.15, 1e-6, 0.5)
        delays.append(t_first)
    assert delays[0] / delays[1] == pytest.approx(2.0, rel=0.03)


def test_exhaust_o2_reading_reaches_63_pct_at_transport_delay_plus_t63_ms(sm, cfg):
    v0 = _true(cfg, X_Oem=0.05)
    _settle(sm, v0, 3.0)
    Q = v0["W_t"] * cfg.airpath.R_e * v0["T_em"] / cfg.airpath.p_amb
    delay = cfg.sensors.o2_em_transport_m3 / Q
    t63 = _t_cross(sm, _true(cfg, X_Oem=0.10), "o2_em", 0.05, 0.10, 1.0 - math.exp(-1.0), 1.0)
    assert t63 == pytest.approx(delay + cfg.sensors.o2_em_t63_s, abs=3 * H)
    assert 0.01 <= delay <= 0.06


def test_sensor_lags_are_the_same_at_the_5_ms_air_path_substep_within_one_substep(cfg):
    h = cfg.airpath.substep_s
    sm = SensorModels(cfg.sensors, cfg.airpath, h)
    for _ in range(200):
        sm.step(h, **_true(cfg, W_c=0.10))
    t63 = math.inf
    for k in range(1, 20):
        sm.step(h, **_true(cfg, W_c=0.20))
        if sm.maf_kg_s >= 0.10 + 0.10 * (1.0 - math.exp(-1.0)):
            t63 = k * h
            break
    assert abs(t63 - cfg.sensors.maf_tau_s) <= h


def test_sensors_call_is_a_pure_read_the_state_advances_only_in_advance():
    eng = settled_engine(1200, 2.0, 0.7, 0.25, t_s=2.0)
    eng.set_targets(Targets(speed_rpm=1200, boost_bar=2.5, phi=0.7, egr=0.25))
    eng.advance(0.3)  # mid-transient: every lag is moving
    first = eng.sensors()
    for _ in range(50):
        assert eng.sensors() == first
    eng.advance(0.01)
    assert eng.sensors().p_im_kpa != first.p_im_kpa


def test_readings_lag_the_true_values_during_a_boost_step_kpa_K():
    eng = settled_engine(1200, 1.5, 0.7, 0.25, t_s=8.0)
    eng.set_targets(Targets(speed_rpm=1200, boost_bar=2.5, phi=0.7, egr=0.25))
    eng.advance(1.0)
    s, a = eng.sensors(), eng.air
    assert s.p_im_kpa < a.p_im * 1e-3  # rising boost: the filtered MAP trails it
    assert abs(s.t_im_K - a.T_im) > 0.2  # the thermocouple trails the charge temperature


def test_ecu_phi_from_commanded_fuel_and_lagged_maf_equals_true_phi_in_steady_state():
    eng = settled_engine(1500, 2.0, 0.9, 0.5)
    assert eng.sensors().phi == pytest.approx(eng._phi_true(), rel=2e-3)


def test_ecu_phi_deviates_from_true_phi_while_the_maf_and_o2_readings_lag_an_egr_step():
    eng = settled_engine(1500, 2.0, 0.9, 0.0)
    eng.set_targets(Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.5))
    dev = 0.0
    for _ in range(100):
        eng.advance(0.01)
        dev = max(dev, abs(eng.sensors().phi - eng._phi_true()))
    assert dev > 0.02


def test_bias_is_applied_on_top_of_the_lagged_readings_kpa_K():
    b = SensorBias(pim_bar=0.05, tim_K=3.0, phi=0.02)
    e0 = settled_engine(1200, 2.0, 0.7, 0.25, t_s=3.0)
    e1 = settled_engine(1200, 2.0, 0.7, 0.25, t_s=3.0, bias=b)
    s0, s1 = e0.sensors(), e1.sensors()
    assert s1.p_im_kpa - s0.p_im_kpa == pytest.approx(5.0, abs=1e-9)
    assert s1.t_im_K - s0.t_im_K == pytest.approx(3.0, abs=1e-9)
    assert s1.phi - s0.phi == pytest.approx(0.02, abs=1e-9)
    assert s1.p_im_kpa - 5.0 == pytest.approx(e1.sens.map_Pa * 1e-3)


def test_intake_o2_reading_lags_the_true_egr_change_in_a_case4_egr_step_0_to_50_pct_s():
    eng = settled_engine(1500, 2.0, 0.9, 0.0)
    eng.set_targets(Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.5))
    x_oc = eng.cfg.airpath.X_Oc
    t_true = t_read = None
    t = 0.0
    while t < 2.0 and t_read is None:
        eng.advance(0.005)
        t += 0.005
        s = eng.sensors()
        if t_true is None and eng.air.x_mz >= 0.25:  # the EGR the cylinders draw, half-way
            t_true = t
        egr_read = (x_oc - s.x_o2_im) / (x_oc - s.x_o2_em)  # paper Eq. 1 from the readings
        if egr_read >= 0.25:
            t_read = t
    assert t_true is not None and t_read is not None
    assert 0.08 <= t_read - t_true <= 0.4  # UEGO t63 + transport, partly offset by the exhaust-O2 lag


def test_sensor_config_rejects_nonpositive_time_constants():
    from emulator.plant.config import PlantConfigError, parse_engine_config

    cfg = load_engine_config()
    bad = dataclasses.replace(cfg, sensors=dataclasses.replace(cfg.sensors, maf_tau_s=0.0))
    with pytest.raises(PlantConfigError, match=r"^sensors.maf_tau_s: expected > 0 and <= 1 s, got 0.0$"):
        parse_engine_config(dataclasses.asdict(bad))


def test_fresh_engine_reads_ambient_before_the_first_advance():
    eng = Engine(load_engine_config())
    s = eng.sensors()
    assert s.p_im_kpa == pytest.approx(eng.cfg.airpath.p_amb * 1e-3)
    assert s.x_o2_im == s.x_o2_em == pytest.approx(eng.cfg.airpath.X_Oc)


def test_exhaust_pressure_reading_reaches_63_pct_of_a_step_at_its_time_constant(sm, cfg):
    _settle(sm, {**_true(cfg), "p_em": 2.0e5}, 0.5)
    t63 = _t_cross(sm, {**_true(cfg), "p_em": 3.0e5}, "pem_Pa", 2.0e5, 3.0e5, 1.0 - math.exp(-1.0), 0.5)
    assert t63 == pytest.approx(cfg.sensors.pem_tau_s, abs=2 * H)


def test_exhaust_pressure_reading_trails_the_manifold_while_the_boost_rises_kpa():
    eng = settled_engine(1200, 1.5, 0.7, 0.25, t_s=8.0)
    assert eng.sensors().p_em_sensor_kpa == pytest.approx(eng.air.p_em * 1e-3, rel=1e-3)  # settled
    eng.set_targets(Targets(speed_rpm=1200, boost_bar=2.5, phi=0.7, egr=0.25))
    eng.advance(0.5)
    assert eng.sensors().p_em_sensor_kpa < eng.air.p_em * 1e-3


def test_a_trace_of_substeps_reads_exactly_as_the_same_substeps_one_at_a_time_past_the_history_size(cfg):
    """The air path hands its substeps as one array (``run``); the readings are ``step``'s, bit for bit,
    also when a nearly stopped flow keeps 6000 entries in the UEGO transport lines (more than they start
    with, so the history grows)."""
    import numpy as np

    from emulator.plant._air_kernels import TRACE_COLUMNS

    rows = [_true(cfg.airpath, W_ei=1e-7 if k < 6000 else 0.25, W_t=1e-7 if k < 6000 else 0.2,
                  X_Oim=0.15 + 1e-5 * k, p_em=2.4e5) for k in range(7000)]
    one, many = (SensorModels(cfg.sensors, cfg.airpath, H) for _ in range(2))
    for v in rows:
        one.step(H, **v)
    many.run(H, np.array([[v[c] for c in TRACE_COLUMNS] for v in rows]))
    names = ("map_Pa", "maf_kg_s", "tim_K", "o2_im", "o2_em", "pem_Pa", "Q_im", "Q_em")
    assert [getattr(many, a) for a in names] == [getattr(one, a) for a in names]
    assert many.o2_im > 0.19  # the transport line delivered the late (higher) values
