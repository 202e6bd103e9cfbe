"""PNG plots of a scored run, after the paper's Figs. 8-12 and 20-21 (matplotlib, Agg canvas only).

Figures are drawn on :class:`matplotlib.figure.Figure` with an explicit Agg canvas, so pyplot and
the process-wide backend are never touched. A plot whose data is absent from the log is skipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .metrics import PAPER_BAND_CAD, TIGHT_BANDS_CAD
from .score import RunData

_DPI = 110


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def _reference_steps(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """Reference in force (CAD) at every combustion event of the run, sorted by time (s)."""
    t = np.concatenate([s.time_s for s in run.cylinders.values()])
    r = np.concatenate([s.ca50_ref for s in run.cylinders.values()])
    order = np.argsort(t, kind="stable")
    return t[order], r[order]


def plot_ca50(run: RunData, path: Path) -> Path | None:
    """CA50 of every cylinder vs time with the reference dashed (Figs. 8-9); ``None`` without data."""
    if not any(s.fired.any() for s in run.cylinders.values()):
        return None
    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    for cyl, s in run.cylinders.items():
        ax.plot(s.time_s[s.fired], s.ca50[s.fired], lw=0.9, label=f"Cylinder {cyl}")
    t_ref, ref = _reference_steps(run)
    ax.plot(t_ref, ref, "k--", lw=1.2, drawstyle="steps-post", label="Reference CA50")
    ax.fill_between(t_ref, ref - PAPER_BAND_CAD, ref + PAPER_BAND_CAD, step="post", color="0.5", alpha=0.15,
                    lw=0, label=f"Reference ±{PAPER_BAND_CAD:g} CAD")  # fmt: skip
    ax.set_title("CA50 of all cylinders")
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("CA50 (CAD aTDC)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, ncol=2)
    return _save(fig, path)


#: Error plot's y range (CAD): the bands and the settling, not the start-up's first cycles.
ERROR_YLIM_CAD = 3.0


def plot_error(run: RunData, path: Path) -> Path | None:
    """CA50 - reference of every controlled cylinder vs time with the score's bands: ±1 CAD (the
    paper's), ±0.5 and ±0.1 CAD (score v2), y clipped to ±3 CAD; ``None`` without controlled data."""
    series = [(cyl, s, s.controlled()) for cyl, s in run.cylinders.items()]
    series = [(cyl, s, mask) for cyl, s, mask in series if mask.any()]
    if not series:
        return None
    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    for cyl, s, mask in series:
        ax.plot(s.time_s[mask], s.error[mask], lw=0.9, label=f"Cylinder {cyl}")
    for band, style in zip((PAPER_BAND_CAD, *TIGHT_BANDS_CAD), ("--", "-.", ":"), strict=True):
        for sign in (1.0, -1.0):
            ax.axhline(sign * band, color="k", ls=style, lw=0.9, label=f"±{band:g} CAD" if sign > 0 else None)
    ax.set_ylim(-ERROR_YLIM_CAD, ERROR_YLIM_CAD)
    ax.set_title("CA50 error of all cylinders (controlled cycles) and the score's bands")
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("CA50 - reference (CAD)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, ncol=3)
    return _save(fig, path)


def plot_soi(run: RunData, path: Path, cylinder: int = 1) -> Path | None:
    """Applied (and commanded, if logged) SOI of one cylinder vs time (Fig. 12); ``None`` without data."""
    s = run.cylinders.get(cylinder)
    if s is None or s.time_s.size == 0:
        return None
    fig = Figure(figsize=(8, 4))
    ax = fig.add_subplot()
    fuelled = s.soi_source != 3
    ax.plot(s.time_s[fuelled], s.soi[fuelled], lw=1.0, label="Applied SOI (COMBUSTION)")
    cmd = run.commands.get(cylinder)
    if cmd is not None and cmd.time_s.size:
        ax.plot(cmd.time_s, cmd.soi, ".", ms=2.5, label="Commanded SOI (SOI_CMD)")
    ax.set_title(f"SOI in cylinder {cylinder}")
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("SOI (CAD aTDC)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_pim(run: RunData, path: Path) -> Path | None:
    """Average intake manifold pressure (bar, absolute) vs time (Fig. 11); ``None`` without AIRPATH."""
    if run.pim_time_s.size == 0:
        return None
    fig = Figure(figsize=(8, 4))
    ax = fig.add_subplot()
    ax.plot(run.pim_time_s, run.pim_bar, lw=1.0, label="Intake manifold pressure")
    ax.set_title("Average intake manifold pressure")
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("Pressure (bar, absolute)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_states(run: RunData, path: Path, cylinder: int = 1) -> Path | None:
    """Observed X1Hat/X2Hat vs true x1/x2 of one cylinder (Figs. 20-21, two subplots).

    The true states are the run's (:class:`bench.score.TruthSeries`): formed from SIM_TRUTH's physical
    truth in the controller model's coordinates. ``None`` unless both CTRL_STATUS and SIM_TRUTH page 1
    of that cylinder are in the log.
    """
    est, true = run.states.get(cylinder), run.truth.get(cylinder)
    if est is None or true is None or est.time_s.size == 0 or true.time_s.size == 0:
        return None
    fig = Figure(figsize=(8, 6))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(true.time_s, true.x1, lw=1.2, label="Actual $x_1$ (SIM_TRUTH, model coordinates)")
    ax1.plot(est.time_s, est.x1hat, "--", lw=1.0, label="Observed $\\hat{x}_1$ (CTRL_STATUS)")
    ax1.set_title(f"Observed vs. actual $x_1$ in cylinder {cylinder}")
    ax1.set_ylabel("$x_1$ (-)")
    ax2.plot(true.time_s, true.x2, lw=1.2, label="Actual $x_2$ (SIM_TRUTH, model coordinates)")
    ax2.plot(est.time_s, est.x2hat, "--", lw=1.0, label="Observed $\\hat{x}_2$ (CTRL_STATUS)")
    ax2.set_title(f"Observed vs. actual $x_2$ in cylinder {cylinder}")
    ax2.set_ylabel("$x_2$ (-)")
    ax2.set_xlabel("Time (s)")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_run(run: RunData, out_dir: str | Path) -> list[Path]:
    """Write ``ca50.png``, ``error.png``, ``soi_cyl1.png``, ``pim.png`` and ``states_cyl1.png`` where
    data allows.

    :returns: the files written (absent data gives no file and no error).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        plot_ca50(run, out / "ca50.png"),
        plot_error(run, out / "error.png"),
        plot_soi(run, out / "soi_cyl1.png"),
        plot_pim(run, out / "pim.png"),
        plot_states(run, out / "states_cyl1.png"),
    ]
    return [p for p in written if p is not None]
