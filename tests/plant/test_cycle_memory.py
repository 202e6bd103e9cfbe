"""The closed cycle keeps caches (per speed and per SOI value) and work buffers (per burn-node count): a
cycle's result must not depend on which cycles ran before it, and the caches must stay bounded."""

import itertools

from emulator.plant import load_engine_config
from emulator.plant.cylinder import CylinderModel

# (p_ivc Pa, T_ivc K, N rpm, phi, x_O2, SOI CAD aTDC, m_fuel kg, T_wall K): near the paper's points
CASE2 = (211000.0, 340.0, 1200.0, 0.73, 0.177, -5.0, 1.78e-4, 450.0)
OTHERS = [  # the same SOI hotter and colder (SOC in other burn cells), other speeds, SOIs (other burn-node
    # counts), loads, a motored and a misfiring cycle
    (300000.0, 420.0, 1200.0, 0.9, 0.21, -5.0, 2.0e-4, 520.0),
    (150000.0, 310.0, 1200.0, 0.5, 0.15, -5.0, 1.2e-4, 400.0),
    (263000.0, 345.0, 1500.0, 0.73, 0.176, -12.3, 2.20e-4, 470.0),
    (158000.0, 337.0, 2100.0, 0.51, 0.219, 4.7, 1.36e-4, 430.0),
    (211000.0, 340.0, 1200.0, 0.73, 0.177, -29.9, 1.78e-4, 450.0),
    (211000.0, 340.0, 1200.0, 0.0, 0.177, -5.0, 0.0, 450.0),
    (120000.0, 300.0, 900.0, 0.2, 0.05, 10.0, 0.4e-4, 400.0),
]


def _model() -> CylinderModel:
    cfg = load_engine_config()
    return CylinderModel(cfg.geometry, cfg.combustion, cfg.injection)


def test_a_cycle_gives_the_same_result_to_the_last_bit_after_any_other_cycles():
    fresh = _model().cycle(*CASE2)
    used = _model()
    for args in OTHERS:
        used.cycle(*args)
        assert used.cycle(*CASE2) == fresh  # NamedTuple of floats: exact equality


def test_the_same_soi_at_another_speed_and_load_gives_the_result_of_a_fresh_model():
    used = _model()
    used.cycle(*CASE2)
    other = (263000.0, 345.0, 1500.0, 0.73, 0.176, -5.0, 2.20e-4, 470.0)  # SOI of CASE2, cached
    assert used.cycle(*other) == _model().cycle(*other)


def test_the_per_soi_cache_stays_bounded_over_a_thousand_distinct_sois():
    m = _model()
    for k, soi in zip(range(1000), itertools.count(-20.0, 0.01)):
        m.cycle(*CASE2[:5], soi, CASE2[6], CASE2[7] + 0.01 * k)
    assert len(m._soi_cache) <= 257
    assert len(m._nb_bufs) <= m._tau_b.size


def test_a_sweep_run_on_one_model_gives_the_results_of_fresh_models_to_the_last_bit():
    used = _model()
    for soi, t_ivc, p_ivc in itertools.product((-5.0, -5.37, -12.0), (310.0, 340.0, 380.0, 420.0),
                                              (150000.0, 260000.0)):
        args = (p_ivc, t_ivc, 1200.0, 0.73, 0.177, soi, 1.78e-4, 450.0)
        assert used.cycle(*args) == _model().cycle(*args), args
