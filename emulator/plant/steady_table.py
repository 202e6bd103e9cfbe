"""Print the plant's steady state at the paper's operating points as a Markdown table.

``python -m emulator.plant.steady_table``: 10 s from ambient at each point and one cycle in firing order (so
each cylinder's residual memory is of the settled state), then per cylinder the SOI (CAD aTDC) that gives the
noise-free CA50 = 8 CAD, found by bisection on the plant itself.
"""

from __future__ import annotations

import sys

from . import Engine, Targets, load_engine_config

POINTS = (
    ("Case 1 OP1", Targets(1200, 300, 1.5, 0.7, 0.25)),
    ("Case 1 OP2", Targets(1200, 300, 2.5, 0.7, 0.25)),
    ("Case 2", Targets(1200, 300, 2.0, 0.7, 0.25)),
    ("Case 3 OP1", Targets(1200, 300, 2.0, 0.5, 0.25)),
    ("Case 3 OP2", Targets(1500, 300, 2.0, 0.9, 0.25)),
    ("Case 4 OP1", Targets(1200, 300, 2.0, 0.5, 0.0)),
    ("Case 4 OP2", Targets(1500, 300, 2.0, 0.9, 0.5)),
)


def table(settle_s: float = 10.0) -> str:
    cfg = load_engine_config()
    lines = [
        "| point (rpm / bar / phi / EGR) | p_im (bar) | EGR | x_r "
        "| SOI for CA50 = 8, cylinders 1..6 (CAD aTDC) |",
        "|---|---|---|---|---|",
    ]
    for name, targets in POINTS:
        engine = Engine(cfg, seed=0)
        engine.set_targets(targets)
        for cylinder in range(1, 7):
            engine.combust(cylinder, -5.0, True)
        engine.advance(settle_s)
        for cylinder in cfg.geometry.firing_order:  # one cycle at the settled state (per-cylinder memory)
            engine.advance(120.0 / targets.speed_rpm / cfg.geometry.n_cyl)
            engine.combust(cylinder, -5.0, True)
        sensors = engine.sensors()
        sois = " ".join(f"{engine.soi_for_ca50(c, 8.0):.2f}" for c in range(1, 7))
        label = f"{name} {targets.speed_rpm:.0f} / {targets.boost_bar} / {targets.phi} / {targets.egr:.0%}"
        p_im_bar = sensors.p_im_kpa / 100
        lines.append(f"| {label} | {p_im_bar:.3f} | {sensors.egr_frac:.3f} | {sensors.x_r:.3f} | {sois} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(table())
