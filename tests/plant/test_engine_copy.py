"""A copy of the plant (``copy.deepcopy``, as the realtime warm-up makes one, or a pickle) runs exactly as
the original: the closed cycle's work buffers and their views are rebuilt, not copied (a copied view no
longer shares its base; the copy then read uninitialised memory and failed about one run in ten)."""

from __future__ import annotations

import copy
import pickle

from emulator.plant import Engine, Targets, load_engine_config


def _run(engine: Engine) -> list[tuple]:
    out = []
    for step in range(24):
        engine.advance(0.02)
        for cylinder in (1, 5, 3, 6, 2, 4):
            r = engine.combust(cylinder, -6.0 + 0.25 * (step % 4), True)
            out.append((r.ca50_cad, r.imep_bar, r.p_max_bar))
    return out


def test_a_deep_copy_of_a_fresh_engine_runs_exactly_as_the_engine() -> None:
    cfg = load_engine_config()
    expected = _run(Engine(cfg))
    assert _run(copy.deepcopy(Engine(cfg))) == expected


def test_a_copy_taken_mid_run_continues_exactly_as_the_original() -> None:
    engine = Engine(load_engine_config())
    engine.set_targets(Targets(speed_rpm=1500.0, boost_bar=2.0))
    _run(engine)
    twin = copy.deepcopy(engine)
    assert _run(twin) == _run(engine)


def test_a_pickled_engine_runs_exactly_as_the_engine() -> None:
    cfg = load_engine_config()
    expected = _run(Engine(cfg))
    assert _run(pickle.loads(pickle.dumps(Engine(cfg)))) == expected
