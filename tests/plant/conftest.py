import pytest

from emulator.plant import Engine, Targets, load_engine_config

CASES = {  # paper Tables 7-10 operating points: speed, boost, phi, egr
    "case1_op1": (1200, 1.5, 0.7, 0.25),
    "case1_op2": (1200, 2.5, 0.7, 0.25),
    "case2": (1200, 2.0, 0.7, 0.25),
    "case3_op1": (1200, 2.0, 0.5, 0.25),
    "case3_op2": (1500, 2.0, 0.9, 0.25),
    "case4_op1": (1200, 2.0, 0.5, 0.0),
    "case4_op2": (1500, 2.0, 0.9, 0.5),
}


def settled_engine(n, boost, phi, egr, t_s=8.0, **kw):
    eng = Engine(load_engine_config(), **kw)
    eng.set_targets(Targets(speed_rpm=n, charge_temp_K=300, boost_bar=boost, phi=phi, egr=egr))
    for c in range(1, 7):
        eng.combust(c, -5.0, True)
    eng.advance(t_s)
    return eng


@pytest.fixture(scope="session")
def cfg():
    return load_engine_config()
