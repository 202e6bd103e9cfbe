"""Helpers of the in-cylinder tests: an engine settled at an operating point with one fired cycle."""

from emulator.plant import Engine, Targets, load_engine_config


def settled_fired(n, boost, phi, egr, t_s=8.0, charge_temp_K=300.0, soi=-5.0, **kw):
    """Engine after ``t_s`` at the targets, then one cycle in firing order (fresh per-cylinder EVO states)."""
    eng = Engine(load_engine_config(), **kw)
    eng.set_targets(Targets(speed_rpm=n, charge_temp_K=charge_temp_K, boost_bar=boost, phi=phi, egr=egr))
    for c in range(1, 7):
        eng.combust(c, soi, True)
    eng.advance(t_s)
    dt = 120.0 / eng.air.n_e / 6.0
    for c in eng.cfg.geometry.firing_order:
        eng.advance(dt)
        eng.combust(c, soi, True)
    return eng
