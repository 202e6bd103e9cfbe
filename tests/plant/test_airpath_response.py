from emulator.plant import Engine, Targets, load_engine_config


def _trace(targets, t_end_s, dt_s=0.01, pre=None):
    eng = Engine(load_engine_config())
    eng.set_targets(pre or targets)
    out = []
    t = 0.0
    while t < t_end_s:
        if pre is not None and abs(t - 8.0) < 1e-9:
            eng.set_targets(targets)
        eng.advance(dt_s)
        t = round(t + dt_s, 6)
        out.append((t, eng.sensors()))
    return out


def test_boost_from_ambient_rises_with_overshoot_then_settles_like_fig11():
    tr = _trace(Targets(speed_rpm=1200, boost_bar=1.5, phi=0.7, egr=0.25), 8.0)
    p = [(t, s.p_im_kpa / 100.0) for t, s in tr]
    assert p[0][1] < 1.1
    t_pk, p_pk = max(p, key=lambda x: x[1])
    assert 0.8 < t_pk < 2.0 and p_pk > 1.6
    assert all(abs(v - 1.5) < 0.045 for t, v in p if t > 6.0)


def test_egr_step_0_to_50_pct_reaches_90_pct_within_0p5_to_1p2_s():
    base = Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.0)
    tr = _trace(Targets(speed_rpm=1500, boost_bar=2.0, phi=0.9, egr=0.5), 10.0, pre=base)
    t90 = next(t for t, s in tr if t > 8.0 and s.egr_frac >= 0.45)
    assert 0.5 <= t90 - 8.0 <= 1.2
