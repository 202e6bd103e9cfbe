"""The dynamic residual-fraction estimate (controller.residual): its physics, and the emulated engine's
true X_r (SIM_TRUTH's quantity) at the paper's operating points as the reference."""

from __future__ import annotations

import math

import pytest

from controller.model import egr_from_o2, load_model, p_ivc_bar, t_ivc_K
from controller.residual import X_R_RANGE, residual_fraction
from emulator.plant import Engine, load_engine_config
from emulator.plant.steady_table import POINTS

CASE2 = {"p_em_bar": 2.6, "t_em_K": 870.0, "p_ivc_bar": 2.0, "t_ivc_K": 340.0}


def test_residual_fraction_rises_with_exhaust_pressure_and_falls_with_exhaust_temperature() -> None:
    base = residual_fraction(**CASE2)
    assert residual_fraction(**{**CASE2, "p_em_bar": 2.9}) > base
    assert residual_fraction(**{**CASE2, "t_em_K": 950.0}) < base
    assert residual_fraction(**{**CASE2, "p_ivc_bar": 2.3}) < base


def test_residual_fraction_is_the_ideal_gas_mass_ratio_at_evc_over_the_fresh_charge() -> None:
    from controller.geometry import cylinder_volume_m3

    m_r = 2.6 * cylinder_volume_m3(29.0) / (1.2 * 870.0)
    m_ivc = 2.0 * cylinder_volume_m3(-148.5) / 340.0
    assert residual_fraction(**CASE2) == pytest.approx(m_r / (m_ivc - m_r), rel=1e-12)


def test_a_cold_exhaust_reading_is_held_at_the_papers_largest_residual_fraction() -> None:
    assert residual_fraction(**{**CASE2, "t_em_K": 298.0}) == X_R_RANGE[1]


@pytest.mark.parametrize("bad", [{"p_em_bar": 0.0}, {"t_em_K": math.nan}, {"temperature_ratio": -1.0}])
def test_non_physical_inputs_are_a_value_error(bad: dict) -> None:
    with pytest.raises(ValueError):
        residual_fraction(**{**CASE2, **bad})


@pytest.mark.parametrize(("name", "targets"), POINTS, ids=[name for name, _ in POINTS])
def test_the_estimate_from_the_engines_signals_is_within_15_percent_of_the_plants_true_residual(
    name: str, targets
) -> None:
    cfg = load_engine_config()
    engine = Engine(cfg, seed=0)
    engine.set_targets(targets)
    for cylinder in range(1, 7):
        engine.combust(cylinder, -5.0, True)
    for _ in range(60):  # 6 s of firing in firing order: the residual memory and the walls settle
        for cylinder in cfg.geometry.firing_order:
            engine.advance(120.0 / targets.speed_rpm / cfg.geometry.n_cyl)
            engine.combust(cylinder, -5.0, True)
        engine.advance(0.1 - 120.0 / targets.speed_rpm)
    s = engine.sensors()
    model = load_model(None)
    egr = egr_from_o2(s.x_o2_amb, s.x_o2_im, s.x_o2_em)
    kw = {"t_im_K": s.t_im_K, "p_im_bar": s.p_im_kpa / 100.0, "speed_rpm": s.speed_rpm}
    for cylinder in range(1, 7):
        true_x_r = engine.cylinder_state(cylinder)[1]
        estimate = residual_fraction(
            p_em_bar=s.p_em_sensor_kpa / 100.0,
            t_em_K=float(engine.air.out.T_em),
            p_ivc_bar=p_ivc_bar(model, cylinder, **kw),
            t_ivc_K=t_ivc_K(model, cylinder, **kw, phi=s.phi, egr=egr),
        )
        assert estimate == pytest.approx(true_x_r, rel=0.15)
