"""Regression check of the plant outputs (for speed work: results must not change beyond round-off).

Records, at the paper's operating points (tests/plant/conftest.py CASES, engine settled with
tests/plant/cyl_util.py ``settled_fired``), for every cylinder and SOI -10 / -7.5 / -5 / -2.5 / 0 CAD (each
event from the same per-cylinder memory): CA50, SOC, CA10-90, IMEP, p_max, x_r, T_IVC, P_IVC, the next EVO
state and blowdown mass, the wall heat flow; plus a motored event per cylinder and a 2 s closed simulation
(bench_plant's loop, every event and the final air-path / sensor state).

Usage:
  python benchmarks/plant_regression.py record ref.json
  python benchmarks/plant_regression.py compare ref.json [--tol 1e-6]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "plant"))

from conftest import CASES  # noqa: E402
from cyl_util import settled_fired  # noqa: E402

from emulator.plant import Engine, Targets, load_engine_config  # noqa: E402

SOIS = (-10.0, -7.5, -5.0, -2.5, 0.0)
#: quantities in CAD (compared absolutely, scale 1 CAD); everything else relative
_CAD = {"ca50", "soc", "bd"}


def _event(eng: Engine, c: int, soi: float, fueled: bool = True) -> dict:
    r = eng.combust(c, soi, fueled)
    i = c - 1
    e = eng._evo[i]
    return {"ca50": r.ca50_cad, "soc": r.soc_cad, "bd": r.burn_duration_cad, "imep": r.imep_bar,
            "pmax": r.p_max_bar, "xr": r.truth.x_r, "tivc": r.truth.t_ivc_K, "pivc": r.truth.p_ivc_bar,
            "egr": r.truth.egr, "p_evo": e[0], "t_evo": e[1], "xo2_evo": e[2], "m_bd": e[4],
            "qw": eng._q_wall_w[i], "twall": eng._t_wall[i]}


def record() -> dict:
    """All figures of the current code."""
    out: dict = {}
    for name, (n, boost, phi, egr) in CASES.items():
        eng = settled_fired(n, boost, phi, egr)
        mem = eng.snapshot()
        for c in range(1, 7):
            for soi in SOIS:
                eng.restore(mem)
                out[f"{name}/c{c}/soi{soi}"] = _event(eng, c, soi)
            eng.restore(mem)
            out[f"{name}/c{c}/motored"] = _event(eng, c, -5.0, False)
    cfg = load_engine_config()
    eng = Engine(cfg, seed=0)
    eng.set_targets(Targets(speed_rpm=1200, charge_temp_K=300, boost_bar=2.0, phi=0.7, egr=0.25))
    dt = 720.0 / 6 / (6.0 * 1200)
    order = cfg.geometry.firing_order
    for k in range(240):
        eng.advance(dt)
        out[f"sim/{k}"] = _event(eng, order[k % 6], -5.0 + 0.02 * (k % 50), k >= 6)
    a, s = eng.air, eng.sens
    out["sim/state"] = {"p_im": a.p_im, "p_em": a.p_em, "X_Oim": a.X_Oim, "X_Oem": a.X_Oem, "w_t": a.w_t,
                        "T_im": a.T_im, "x_mz": a.x_mz, "map": s.map_Pa, "maf": s.maf_kg_s, "tim": s.tim_K,
                        "o2_im": s.o2_im, "o2_em": s.o2_em, **{f"runner{i}": eng.mixing.runner_egr(i)
                                                               for i in range(6)}}
    return out


def compare(ref: dict, cur: dict) -> tuple[dict, int]:
    """Max difference per quantity: {q: (max diff, key)}; diffs relative (CAD quantities: in CAD)."""
    worst: dict = {}
    bad_none = 0
    for key, rv in ref.items():
        cv = cur[key]
        for q, a in rv.items():
            b = cv[q]
            if a is None or b is None:
                bad_none += (a is None) != (b is None)
                continue
            d = abs(b - a) if q in _CAD else abs(b - a) / max(abs(a), 1e-300)
            if not math.isfinite(d):
                d = math.inf
            if d > worst.get(q, (-1.0, ""))[0]:
                worst[q] = (d, key)
    return worst, bad_none


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=("record", "compare"))
    ap.add_argument("file")
    ap.add_argument("--tol", type=float, default=1e-6)
    a = ap.parse_args()
    cur = record()
    if a.mode == "record":
        Path(a.file).write_text(json.dumps(cur))
        print(f"recorded {len(cur)} events to {a.file}")
        return
    worst, bad_none = compare(json.loads(Path(a.file).read_text()), cur)
    ok = bad_none == 0
    for q, (d, key) in sorted(worst.items()):
        flag = "" if d <= a.tol else "  <-- over tolerance"
        ok &= d <= a.tol
        print(f"  {q:8s} max {'|d| CAD' if q in _CAD else 'rel'} {d:.3e} at {key}{flag}")
    print(f"fired/unfired mismatches: {bad_none}")
    print("OK" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
