import dataclasses

import numpy as np
import pytest
from cyl_util import settled_fired as settled_engine


def test_ca50_rises_monotonically_with_later_soi_over_minus10_to_0_cad():
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    ca50 = [eng.combust(1, soi).ca50_cad for soi in np.linspace(-10.0, 0.0, 41)]
    assert np.all(np.diff(ca50) > 0.0)


def test_ca50_has_no_grid_jitter_below_0p01_cad():
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    soi = np.linspace(-6.0, -5.0, 101)
    ca50 = _ca50_at_fixed_memory(eng, soi)
    second = np.diff(ca50, 2)
    assert np.max(np.abs(second)) < 0.01


def _ca50_at_fixed_memory(eng, soi):
    """CA50 of cylinder 1 for each SOI, every event from the same per-cylinder memory (residual, walls)."""
    mem = eng.snapshot()
    out = []
    for s in soi:
        eng.restore(mem)
        out.append(eng.combust(1, float(s)).ca50_cad)
    eng.restore(mem)
    return np.array(out)


def test_ca50_is_monotonic_and_smooth_at_0p01_cad_soi_steps_over_minus10_to_0():
    """Controllers differentiate CA50(SOI): 0.01 CAD SOI steps must give a monotonic, smooth response."""
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    soi = np.round(np.arange(-10.0, 0.005, 0.01), 10)
    ca50 = _ca50_at_fixed_memory(eng, soi)
    d1 = np.diff(ca50)
    assert np.all(d1 > 0.0)
    assert np.max(np.abs(np.diff(ca50, 2))) < 1e-3  # CAD; the grid-cell kinks of the knock integral ~1e-4


def test_higher_boost_shortens_ignition_delay_cad():
    lo = settled_engine(1200, 1.5, 0.7, 0.25).combust(1, -5.0)
    hi = settled_engine(1200, 2.5, 0.7, 0.25).combust(1, -5.0)
    assert hi.soc_cad - hi.soi_cad < lo.soc_cad - lo.soi_cad


def test_more_egr_lengthens_delay_and_burn_duration_cad():
    lo = settled_engine(1200, 2.0, 0.7, 0.0).combust(1, -5.0)
    hi = settled_engine(1200, 2.0, 0.7, 0.5).combust(1, -5.0)
    assert hi.soc_cad - hi.soi_cad > lo.soc_cad - lo.soi_cad
    assert hi.burn_duration_cad > lo.burn_duration_cad
    assert hi.ca50_cad > lo.ca50_cad


def test_ca50_later_with_lower_boost_at_fixed_soi_cad():
    lo = settled_engine(1200, 1.5, 0.5, 0.25).combust(1, -5.0)
    hi = settled_engine(1200, 2.5, 0.5, 0.25).combust(1, -5.0)
    assert lo.ca50_cad > hi.ca50_cad


def test_ca50_later_with_more_egr_at_every_step_of_an_egr_sweep_cad():
    egrs = (0.0, 0.15, 0.3, 0.45)
    ca50 = [settled_engine(1200, 2.0, 0.7, egr, t_s=6.0).combust(1, -5.0).ca50_cad for egr in egrs]
    assert np.all(np.diff(ca50) > 0.0)


def test_colder_charge_lengthens_the_ignition_delay_at_fixed_soi_cad():
    """Engine level: charge temperature target swept down at SOI -5 (each point settled). CA50 itself is not
    asserted here: at a fixed phi a colder (denser) charge also gets more fuel and a higher rail pressure; the
    delay -> CA50 law at a fixed charge and fuel is tested in test_combustion_kernel."""
    res = []
    for t in (330.0, 315.0, 300.0, 285.0):
        eng = settled_engine(1200, 2.0, 0.7, 0.25, t_s=6.0, charge_temp_K=t)
        res.append(eng.combust(1, -5.0))
    delay = np.array([r.soc_cad - r.soi_cad for r in res])
    t_ivc = np.array([r.truth.t_ivc_K for r in res])
    assert np.all(np.diff(t_ivc) < 0.0) and np.all(np.diff(delay) > 0.0)


def test_truth_is_physical_soc_ca50_and_the_charge_phi_of_the_event():
    """The plant reports what it burned and the charge it burned it in; no control-model states."""
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    phi_charge = eng.cylinder_state(3)[4]  # the event's gas exchange (it first advances the wall to now)
    r = eng.combust(3, -4.0)
    t = r.truth
    assert t.soc_cad == r.soc_cad and t.ca50_cad == r.ca50_cad  # noise off: analyser = truth
    assert t.phi == pytest.approx(phi_charge, rel=1e-4) and t.speed_rpm == 1200.0
    # its own charge, not the global phi: the injector drift of cylinder 3 (+2.5 %) shows, within the
    # few per cent of breathing and residual oxygen differences
    assert 0.6 < t.phi < 0.8 and t.phi != pytest.approx(eng._phi_true(), rel=1e-6)
    assert not {f.name for f in dataclasses.fields(t)} & {"x1", "x2"}


def test_unfueled_event_is_motored_with_none_ca50():
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    r = eng.combust(2, -5.0, fueled=False)
    assert not r.fired and r.ca50_cad is None and r.soc_cad is None
    assert r.truth.soc_cad is None and r.truth.ca50_cad is None and r.truth.phi == 0.0
    assert r.p_max_bar > 30.0
