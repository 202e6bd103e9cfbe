"""Kernel tests of CylinderModel.cycle (no air path, fixed IVC states): physics, trends and smoothness.

The inputs are fixed IVC states, so these tests do not move when the air path or gas exchange changes.
"""

import dataclasses
import math

import numpy as np
import pytest
import yaml

import engines
from emulator.plant.config import Combustion, Geometry, Injection
from emulator.plant.cylinder import CylinderModel

KERNEL_INPUTS = {  # p_ivc Pa, T_ivc K, N rpm, phi, x_O2, m_fuel kg: IVC states near the paper's points
    "case1_op1": (158000.0, 337.0, 1200.0, 0.73, 0.177, 1.36e-4),
    "case1_op2": (263000.0, 345.0, 1200.0, 0.73, 0.176, 2.20e-4),
    "case2": (211000.0, 340.0, 1200.0, 0.73, 0.177, 1.78e-4),
    "case3_op1": (211000.0, 343.0, 1200.0, 0.52, 0.189, 1.35e-4),
    "case3_op2": (212000.0, 337.0, 1500.0, 0.94, 0.167, 2.15e-4),
    "case4_op1": (211000.0, 344.0, 1200.0, 0.51, 0.219, 1.57e-4),
    "case4_op2": (212000.0, 339.0, 1500.0, 0.99, 0.110, 1.47e-4),
}
T_WALL = 450.0


def _section(cls: type, data: dict) -> object:
    """Build a config dataclass from its YAML section (lists become tuples)."""
    return cls(**{f.name: tuple(v) if isinstance(v := data[f.name], list) else v
                  for f in dataclasses.fields(cls)})


@pytest.fixture(scope="module")
def model() -> CylinderModel:
    """Cylinder model from the shipped geometry/combustion/injection sections only (no air path)."""
    text = engines.resolve(None).read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    return CylinderModel(_section(Geometry, data["geometry"]), _section(Combustion, data["combustion"]),
                         _section(Injection, data["injection"]))


def _run(model: CylinderModel, name: str, soi: float, m_fuel: float | None = None, **kw):
    p, t, n, phi, xo2, mf = KERNEL_INPUTS[name]
    args = dict(p_ivc_pa=p, t_ivc_k=t, n_rpm=n, phi=phi, x_o2=xo2, soi_cad=float(soi),
                m_fuel_kg=mf if m_fuel is None else m_fuel, t_wall_k=T_WALL)
    args.update(kw)
    return model.cycle(**args)


@pytest.mark.parametrize("name", list(KERNEL_INPUTS))
def test_ca50_is_monotonic_and_smooth_in_soi_at_0p01_cad_steps(model, name):
    soi = np.round(np.arange(-10.0, 0.005, 0.01), 10)
    ca50 = np.array([_run(model, name, s).ca50_cad for s in soi])
    d1 = np.diff(ca50)
    assert np.all(d1 > 0.0)
    assert np.all((d1 > 0.5 * 0.01) & (d1 < 1.5 * 0.01))  # dCA50/dSOI within 0.5..1.5: no jumps
    assert np.max(np.abs(np.diff(ca50, 2))) < 1e-3  # CAD: only the knock-integral cells kink (~1e-4)


@pytest.mark.parametrize("name", list(KERNEL_INPUTS))
def test_fired_cycle_is_ordered_and_physical(model, name):
    for soi in (-12.0, -5.0, 5.0):
        o = _run(model, name, soi)
        assert o.soc_cad is not None and o.soc_cad >= soi
        assert o.soc_cad < o.ca10_cad < o.ca50_cad < o.ca90_cad
        assert 3.0 < o.imep_bar < 40.0 and 40.0 < o.p_max_bar < 300.0
        assert 0.9 < o.x_burn <= 0.98 + 1e-12 and o.q_wall_j > 0.0
        assert 600.0 < o.t_evo_k < 1600.0 and 2e5 < o.p_evo_pa < 15e5


def test_motored_pressure_follows_the_polytropic_law_with_n_1p33_to_1p37(model):
    """Motored trace vs p_IVC (V_IVC/V)^n: the apparent exponent at TDC lies in the reference range."""
    mot = _run(model, "case2", -5.0, m_fuel=0.0)
    p_ivc = KERNEL_INPUTS["case2"][0]
    ratio = model.V[0] / model.V.min()
    n_app = math.log(mot.p_max_bar * 1e5 / p_ivc) / math.log(ratio)
    assert 1.33 <= n_app <= 1.37
    adiabatic = p_ivc * ratio**model.c.gamma_motored / 1e5
    assert mot.p_max_bar < adiabatic  # the Woschni loss lowers the peak below the adiabatic polytrope


def test_motored_cycle_has_no_combustion_and_lower_pressure(model):
    fired = _run(model, "case2", -5.0)
    mot = _run(model, "case2", -5.0, m_fuel=0.0)
    assert mot.soc_cad is None and mot.ca10_cad is None and mot.ca50_cad is None and mot.ca90_cad is None
    assert 40.0 < mot.p_max_bar < fired.p_max_bar
    assert mot.imep_bar < 0.0 < fired.imep_bar  # gross IVC..EVO IMEP of a motored cycle: wall loss only
    assert mot.q_wall_j > 0.0 and mot.x_burn == 0.0


def test_cold_charge_misfires_and_returns_the_motored_cycle(model):
    mis = _run(model, "case2", 5.0, t_ivc_k=150.0)
    mot = _run(model, "case2", 5.0, m_fuel=0.0, t_ivc_k=150.0)
    assert mis.ca50_cad is None and mis.soc_cad is None
    assert math.isclose(mis.imep_bar, mot.imep_bar) and math.isclose(mis.p_max_bar, mot.p_max_bar)


def test_long_delay_beyond_the_scalar_knock_window_is_continuous(model):
    """Delays longer than the scalar loop window continue in the vectorised tail without a step."""
    t_ivc = np.linspace(150.0, 340.0, 381)
    socs = [_run(model, "case2", 5.0, t_ivc_k=float(t)).soc_cad for t in t_ivc]
    fired = np.array([s is not None for s in socs])
    delays = np.array([s - 5.0 for s in socs if s is not None])
    assert fired.any() and not fired.all()  # both a misfire and fired cycles in the sweep
    assert delays.max() > 24.0 > delays.min()  # crosses the scalar window
    assert np.all(np.diff(delays) < 0.0)  # hotter charge -> shorter delay, across the window boundary


@pytest.mark.parametrize("name", list(KERNEL_INPUTS))
def test_colder_charge_at_fixed_soi_gives_longer_delay_and_later_ca50_without_kink_cad(model, name):
    """Sweep T_IVC down at SOI -5: the delay grows (more premixed fuel) and CA50 moves later, smoothly."""
    t0 = KERNEL_INPUTS[name][1]
    t_ivc = np.linspace(t0 + 30.0, t0 - 60.0, 181)
    out = [_run(model, name, -5.0, t_ivc_k=float(t)) for t in t_ivc]
    delay = np.array([o.soc_cad + 5.0 for o in out])
    ca50 = np.array([o.ca50_cad for o in out])
    premix = np.array([o.premix_frac for o in out])
    assert np.all(np.diff(delay) > 0.0)
    assert np.all(np.diff(premix) > 0.0)
    assert np.all(np.diff(ca50) > 0.0)
    d1 = np.diff(ca50)
    # no kink (the old min(0.35, 0.08 delay) premixed law had an O(1) slope break): only the grid cells of the
    # knock integral and of the burn grid leave corners, < 1e-3 CAD
    assert np.max(np.abs(np.diff(d1))) < 0.05 * np.max(d1) + 1e-3


@pytest.mark.parametrize("name", list(KERNEL_INPUTS))
def test_later_ignition_at_fixed_soi_never_gives_earlier_ca50_cad(model, name):
    """Lower O2 only through the delay correlation's exponent: longer delay -> CA50 later (structure)."""
    base = _run(model, name, -5.0)
    slow = dataclasses.replace(model.c, tau_A_ms=model.c.tau_A_ms * 1.6)
    m2 = CylinderModel(model.geo, slow, model.inj)
    later = _run(m2, name, -5.0)
    assert later.soc_cad > base.soc_cad and later.ca50_cad > base.ca50_cad
    assert later.premix_frac > base.premix_frac


def test_less_oxygen_slows_the_mixing_controlled_burn_cad(model):
    """At the same SOC the burn (CA50 - SOC, CA10-90) is slower with less O2 (rate ~ x_O2 / x_O2,ref)."""
    c0 = dataclasses.replace(model.c, tau_o2_exp=0.0)  # same delay for both
    m0 = CylinderModel(model.geo, c0, model.inj)
    hi = _run(m0, "case2", -5.0, x_o2=0.20)
    lo = _run(m0, "case2", -5.0, x_o2=0.14)
    assert lo.soc_cad == pytest.approx(hi.soc_cad, abs=1e-9)
    assert lo.ca50_cad - lo.soc_cad > hi.ca50_cad - hi.soc_cad
    assert lo.ca90_cad - lo.ca10_cad > hi.ca90_cad - hi.ca10_cad


def test_more_fuel_at_a_fixed_rail_pressure_injects_longer_and_burns_later_at_fixed_soi_cad(model):
    flat = CylinderModel(model.geo, model.c, dataclasses.replace(model.inj, rail_fuel_exp=0.0))
    a = _run(flat, "case2", -5.0, m_fuel=1.2e-4)
    b = _run(flat, "case2", -5.0, m_fuel=2.2e-4)
    assert b.ca90_cad > a.ca90_cad and b.ca50_cad > a.ca50_cad and b.imep_bar > a.imep_bar


def test_higher_rail_pressure_burns_faster_cad(model):
    flat = dict(rail_fuel_exp=0.0)
    lo = CylinderModel(model.geo, model.c,
                       dataclasses.replace(model.inj, rail_pressure_bar=1200.0, rail_min_bar=1000.0, **flat))
    hi = CylinderModel(model.geo, model.c, dataclasses.replace(model.inj, rail_pressure_bar=2200.0, **flat))
    a, b = _run(lo, "case2", -5.0), _run(hi, "case2", -5.0)
    assert b.ca50_cad < a.ca50_cad and b.ca90_cad - b.ca10_cad < a.ca90_cad - a.ca10_cad
