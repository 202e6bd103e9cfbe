import ast
import pathlib

import numpy as np
import pytest
from cyl_util import settled_fired as settled_engine

import emulator.plant as plant
import engines
from emulator.plant import Engine, NoiseConfig, PlantInputError, Targets, load_engine_config
from emulator.plant.config import PlantConfigError


def test_runner_egr_spread_is_zero_mean_and_5_to_15_percent():
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    egr = np.array([eng.combust(c, -5.0).truth.egr for c in range(1, 7)])
    rel = egr / eng.sensors().egr_frac - 1.0  # runner maldistribution (intake_mixing.py), zero mean
    assert abs(np.mean(rel)) < 0.005
    assert 0.05 <= np.max(np.abs(rel)) <= 0.15


def test_residual_and_t_ivc_differ_between_cylinders():
    """Spread from the branch pulses, ports and injectors (no fixed T_IVC / P_IVC offsets any more)."""
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    res = [eng.combust(c, -5.0) for c in eng.cfg.geometry.firing_order]
    xr = np.array([r.truth.x_r for r in res])
    t = np.array([r.truth.t_ivc_K for r in res])
    assert xr.max() - xr.min() > 0.001
    assert t.max() - t.min() > 0.3
    assert len(set(np.round(xr, 6))) == 6


def test_commanded_soi_is_not_what_the_cylinder_gets(cfg):
    """The injector offsets shift the actual SOI: same command, different SOC - SOI per cylinder."""
    eng = settled_engine(1200, 2.0, 0.7, 0.25)
    d = [eng.combust(c, -5.0).soc_cad + 5.0 for c in range(1, 7)]
    assert max(d) - min(d) > 0.2


def _ca50s(seed, noise):
    eng = settled_engine(1200, 2.0, 0.7, 0.25, seed=seed, noise=noise)
    return [eng.combust(1, -5.0).ca50_cad for _ in range(10)]


def test_noise_is_off_by_default():
    """Without noise the plant is deterministic; repeated events only converge through the residual memory."""
    v = _ca50s(0, None)
    assert v == _ca50s(0, None)
    assert max(v) - min(v) < 0.05  # CAD: the residual memory of the first events only
    assert abs(v[-1] - v[-2]) < 1e-6


def test_same_seed_identical_different_seed_differs_with_noise():
    nz = NoiseConfig(ca50_ccv_std=0.3, ca50_meas_std=0.5)
    assert _ca50s(1, nz) == _ca50s(1, nz)
    assert _ca50s(1, nz) != _ca50s(2, nz)


@pytest.mark.parametrize(
    "field,value,text",
    [("speed_rpm", 2500, "speed_rpm: expected 500..2100 rpm, got 2500"), ("phi", 1.5, "phi: expected"),
     ("egr", 0.8, "egr: expected"), ("boost_bar", 4.0, "boost_bar: expected")],
)
def test_out_of_envelope_target_raises_clear_error(field, value, text):
    eng = Engine(load_engine_config())
    with pytest.raises(PlantInputError, match=text):
        eng.set_targets(Targets(**{field: value}))


def test_soi_out_of_range_raises():
    with pytest.raises(PlantInputError, match="soi_cad"):
        Engine(load_engine_config()).combust(1, -50.0)


def test_unknown_yaml_key_is_rejected(tmp_path):
    src = engines.resolve(None).read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(src.replace("  grid_cad:", "  grid_cadd: 1.0\n  grid_cad:"))
    with pytest.raises(PlantConfigError, match=r"bad.yaml: combustion.grid_cadd: unknown key; allowed: "):
        load_engine_config(bad)


def test_no_forbidden_imports_in_plant_package():
    forbidden = {"can", "cantools", "time", "logging", "socket", "threading", "dbc", "asyncio", "subprocess"}
    for f in pathlib.Path(plant.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            for n in names:
                assert n.split(".")[0] not in forbidden, f"{f.name} imports {n}"
