"""Kernel tests of CylinderModel.cycle (no air path): regression vs the pre-optimisation code, smoothness.

The inputs are fixed IVC states, so these tests do not move when the air path or gas exchange changes.
"""

import dataclasses
import math

import numpy as np
import pytest
import yaml

import engines
from emulator.plant.config import Combustion, Geometry
from emulator.plant.cylinder import CylinderModel

# Reference values: computed with the ORIGINAL (pre-optimisation: four full pressure passes, secant crossings)
# emulator/plant/cylinder.py of commit ec78307, before the kernel was reorganised for speed. The inputs are
# the IVC states (Engine.cylinder_state) and fuel mass of cylinder 1 at SOI -5 after settled_engine(...) (8 s)
# at the paper operating points of conftest.CASES with that commit's air path (captured with a spy on
# CylinderModel.cycle). Regenerate only for an intended model change, and say so in the commit message.
KERNEL_INPUTS = {  # p_ivc Pa, T_ivc K, N rpm, phi, x_O2, x_dil, m_fuel kg (cylinder 1)
    "case1_op1": (
        149073.50021950362, 337.02625267146055, 1200.0, 0.7278033330654262,
        0.17666060780986692, 0.3228725054766351, 0.00013562352829480178,
    ),
    "case1_op2": (
        248265.5967847228, 338.16809679091546, 1200.0, 0.7278033330654269,
        0.17644796906362284, 0.3245146492271185, 0.00022043128490600609,
    ),
    "case2": (
        198606.58961333835, 337.5839710237028, 1200.0, 0.7278033330654269,
        0.1765543866672821, 0.32369281874759775, 0.00017838275906892996,
    ),
    "case3_op1": (
        198606.58961333835, 335.6517161502752, 1200.0, 0.5170907743136676,
        0.1886114859029994, 0.3329029997399272, 0.0001345317447993059,
    ),
    "case3_op2": (
        196922.12338479227, 335.7432190805962, 1500.0, 0.9406902268188352,
        0.16685329329760834, 0.3124939079812634, 0.00021476871934792633,
    ),
    "case4_op1": (
        198606.58961333835, 342.1094452604074, 1200.0, 0.51,
        0.2227493900589405, 0.07236657369249216, 0.00015747707445391007,
    ),
    "case4_op2": (
        196922.12338479227, 329.09204533334895, 1500.0, 0.9894922977729271,
        0.1085644591333578, 0.5819582041988093, 0.0001469789522225161,
    ),
}

REFERENCE = {  # name: (CA50, SOC, IMEP bar, p_max bar) at SOI = -10, -9, ..., 0 CAD aTDC
    "case1_op1": (
        (
            2.934441, 4.027733, 5.107504, 6.172742, 7.224025, 8.262437,
            9.288995, 10.304389, 11.308851, 12.302075, 13.283153,
        ),
        (
            -5.943820, -5.114040, -4.259780, -3.382151, -2.481903, -1.559425,
            -0.614749, 0.352446, 1.342829, 2.357414, 3.397553,
        ),
        (
            12.882685, 12.938326, 12.993932, 13.036492, 13.064961, 13.079590,
            13.080700, 13.068671, 13.043931, 13.006948, 12.958214,
        ),
        (
            131.661372, 127.878517, 124.091357, 120.416664, 116.624787, 112.962970,
            109.224427, 105.636252, 102.006366, 98.482718, 95.036260,
        ),
    ),
    "case1_op2": (
        (
            2.536827, 3.549034, 4.557347, 5.562951, 6.566470, 7.568550,
            8.569703, 9.570286, 10.570530, 11.570554, 12.570366,
        ),
        (
            -7.515770, -6.631012, -5.730776, -4.817887, -3.890272, -2.947904,
            -1.991277, -1.020696, -0.036281, 0.962032, 1.974493,
        ),
        (
            21.459703, 21.457554, 21.493522, 21.555045, 21.614857, 21.651855,
            21.666389, 21.659028, 21.630446, 21.581402, 21.512718,
        ),
        (
            228.261196, 220.562916, 213.526045, 206.887759, 200.204307, 193.728712,
            187.088991, 180.369316, 173.865174, 167.330767, 160.821933,
        ),
    ),
    "case2": (
        (
            2.846599, 3.888497, 4.920456, 5.944607, 6.962596, 7.975656,
            8.984684, 9.990284, 10.992805, 11.992352, 12.988777,
        ),
        (
            -6.914447, -6.054560, -5.174797, -4.276253, -3.359758, -2.425883,
            -1.474948, -0.507019, 0.478083, 1.480782, 2.501743,
        ),
        (
            17.170762, 17.202381, 17.256101, 17.315807, 17.359512, 17.384811,
            17.392095, 17.381844, 17.354614, 17.311020, 17.251722,
        ),
        (
            178.759636, 173.010938, 167.752184, 162.605265, 157.425474, 152.288534,
            147.034457, 141.928639, 136.799174, 131.721257, 126.794259,
        ),
    ),
    "case3_op1": (
        (
            1.915520, 2.943674, 3.963982, 4.978381, 5.988392, 6.995161,
            7.999530, 9.002080, 10.003162, 11.002911, 12.001233,
        ),
        (
            -6.833283, -5.977090, -5.100379, -4.204283, -3.289665, -2.357122,
            -1.406989, -0.439342, 0.545997, 1.549456, 2.571714,
        ),
        (
            13.348771, 13.350147, 13.380238, 13.420178, 13.448588, 13.463777,
            13.465908, 13.455219, 13.432014, 13.396646, 13.349516,
        ),
        (
            160.217101, 155.497879, 150.979864, 146.743214, 142.283182, 137.939277,
            133.433129, 128.981760, 124.505338, 120.057940, 115.689246,
        ),
    ),
    "case3_op2": (
        (
            4.317847, 5.440779, 6.542934, 7.625593, 8.690645, 9.739908,
            10.774744, 11.795576, 12.802986, 13.796939, 14.776756,
        ),
        (
            -6.166853, -5.330157, -4.470531, -3.589035, -2.686387, -1.763018,
            -0.818945, 0.146855, 1.134546, 2.144596, 3.177778,
        ),
        (
            20.828709, 20.859467, 20.891767, 20.907529, 20.903004, 20.878815,
            20.835660, 20.774305, 20.695562, 20.600283, 20.489346,
        ),
        (
            184.360617, 178.412577, 172.887931, 167.276275, 161.860422, 156.364968,
            151.102226, 145.809009, 140.673988, 135.679779, 130.749343,
        ),
    ),
    "case4_op1": (
        (
            0.819314, 1.813687, 2.806557, 3.798898, 4.791452, 5.784785,
            6.779284, 7.775411, 8.773382, 9.773322, 10.775269,
        ),
        (
            -7.300312, -6.423746, -5.530221, -4.620662, -3.695764, -2.756009,
            -1.802035, -0.832810, 0.151537, 1.151078, 2.166081,
        ),
        (
            15.265315, 15.257009, 15.298186, 15.373003, 15.444970, 15.499998,
            15.538168, 15.559685, 15.564827, 15.553961, 15.527531,
        ),
        (
            184.695479, 178.770427, 173.304537, 168.460590, 163.467018, 158.354315,
            153.298560, 148.086269, 142.776928, 137.605280, 132.424167,
        ),
    ),
    "case4_op2": (
        (
            6.235488, 7.031143, 7.853777, 8.706782, 9.589545, 10.501964,
            11.444448, 12.417913, 13.423780, 14.463961, 15.540862,
        ),
        (
            -4.606350, -3.810705, -2.988068, -2.135059, -1.252295, -0.339875,
            0.602609, 1.576075, 2.581941, 3.622122, 4.699023,
        ),
        (
            14.670734, 14.658364, 14.637264, 14.606717, 14.566123, 14.514930,
            14.452611, 14.378678, 14.292639, 14.193993, 14.082214,
        ),
        (
            143.912438, 141.020910, 137.834289, 134.600523, 130.966395, 127.086626,
            123.225061, 119.087672, 114.735182, 110.217680, 105.573894,
        ),
    ),
}


SOI_REF = np.arange(-10.0, 0.5, 1.0)


def _section(cls: type, data: dict) -> object:
    """Build a config dataclass from its YAML section (lists become tuples)."""
    return cls(**{f.name: tuple(v) if isinstance(v := data[f.name], list) else v
                  for f in dataclasses.fields(cls)})


@pytest.fixture(scope="module")
def model() -> CylinderModel:
    """Cylinder model from the shipped geometry/combustion sections only (independent of the air path)."""
    text = engines.resolve(None).read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    return CylinderModel(_section(Geometry, data["geometry"]), _section(Combustion, data["combustion"]))


def _run(model: CylinderModel, name: str, soi: float, m_fuel: float | None = None):
    a = KERNEL_INPUTS[name]
    return model.cycle(*a[:6], float(soi), a[6] if m_fuel is None else m_fuel)


@pytest.mark.parametrize("name", list(REFERENCE))
def test_ca50_matches_pre_optimisation_reference_within_0p1_cad(model, name):
    ca50, soc, imep, pmax = (np.array(r) for r in REFERENCE[name])
    out = [_run(model, name, s) for s in SOI_REF]
    d_ca50 = np.abs(np.array([o.ca50_cad for o in out]) - ca50)
    assert np.max(d_ca50) < 0.1  # requirement
    assert np.max(d_ca50) < 1e-3  # actual: ~1e-4 CAD (converged Newton vs the old 3-step secant)
    assert np.max(np.abs(np.array([o.soc_cad for o in out]) - soc)) < 1e-5  # same knock integral
    assert np.max(np.abs(np.array([o.imep_bar for o in out]) / imep - 1.0)) < 1e-5
    assert np.max(np.abs(np.array([o.p_max_bar for o in out]) / pmax - 1.0)) < 1e-5


@pytest.mark.parametrize("name", list(KERNEL_INPUTS))
def test_ca50_is_monotonic_and_smooth_in_soi_at_0p01_cad_steps(model, name):
    soi = np.round(np.arange(-10.0, 0.005, 0.01), 10)
    ca50 = np.array([_run(model, name, s).ca50_cad for s in soi])
    d1 = np.diff(ca50)
    assert np.all(d1 > 0.0)
    assert np.all((d1 > 0.5 * 0.01) & (d1 < 1.5 * 0.01))  # dCA50/dSOI within 0.5..1.5: no jumps
    assert np.max(np.abs(np.diff(ca50, 2))) < 1e-3  # only the knock-integral cell kinks (~3e-4) remain


@pytest.mark.parametrize("name", list(KERNEL_INPUTS))
def test_fired_cycle_is_ordered_and_physical(model, name):
    for soi in (-20.0, -5.0, 5.0):
        o = _run(model, name, soi)
        assert o.soc_cad is not None and o.soc_cad >= soi
        assert o.soc_cad < o.ca10_cad < o.ca50_cad < o.ca90_cad
        assert 3.0 < o.imep_bar < 40.0 and 40.0 < o.p_max_bar < 300.0


def test_motored_cycle_has_no_combustion_and_lower_pressure(model):
    fired = _run(model, "case2", -5.0)
    mot = _run(model, "case2", -5.0, m_fuel=0.0)
    assert mot.soc_cad is None and mot.ca10_cad is None and mot.ca50_cad is None and mot.ca90_cad is None
    assert 40.0 < mot.p_max_bar < fired.p_max_bar
    assert mot.imep_bar < 0.0 < fired.imep_bar  # gross IVC..EVO IMEP of a motored cycle: wall loss only


def test_cold_charge_misfires_and_returns_the_motored_cycle(model):
    a = KERNEL_INPUTS["case2"]
    mis = model.cycle(a[0], 150.0, *a[2:6], 5.0, a[6])
    mot = model.cycle(a[0], 150.0, *a[2:6], 5.0, 0.0)
    assert mis.ca50_cad is None and mis.soc_cad is None
    assert math.isclose(mis.imep_bar, mot.imep_bar) and math.isclose(mis.p_max_bar, mot.p_max_bar)


def test_long_delay_beyond_the_scalar_knock_window_is_continuous(model):
    """Delays longer than the scalar loop window continue in the vectorised tail without a step."""
    a = KERNEL_INPUTS["case2"]
    t_ivc = np.linspace(150.0, 340.0, 381)
    socs = [model.cycle(a[0], float(t), *a[2:6], 5.0, a[6]).soc_cad for t in t_ivc]
    fired = np.array([s is not None for s in socs])
    delays = np.array([s - 5.0 for s in socs if s is not None])
    assert fired.any() and not fired.all()  # both a misfire and fired cycles in the sweep
    assert delays.max() > 24.0 > delays.min()  # crosses the scalar window
    assert np.all(np.diff(delays) < 0.0)  # hotter charge -> shorter delay, across the window boundary


def test_long_delay_matches_the_reference_formulation_across_the_window(model):
    """T_IVC 200 K gives a ~24 CAD delay (past the scalar window); values from the pre-optimisation code."""
    a = KERNEL_INPUTS["case2"]
    o = model.cycle(a[0], 200.0, *a[2:6], 5.0, a[6])
    assert abs(o.soc_cad - 28.688019776834782) < 1e-6
    assert abs(o.ca50_cad - 36.621145367343125) < 1e-3
    assert abs(o.imep_bar / 13.68549495349954 - 1.0) < 1e-6
