"""Parity plots of the calibration (paper Figs. 4-5): model prediction against the sweep, per cylinder."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controller.model import CYLINDERS

__all__ = ["parity_png"]


def parity_png(
    path: str | Path,
    title: str,
    quantity: str,
    cylinder: np.ndarray,
    pred: np.ndarray,
    meas: np.ndarray,
    hold: np.ndarray,
) -> Path:
    """Write a 2 x 3 parity plot (one panel per cylinder, +-1 CAD lines) as PNG without a timestamp.

    Parameters
    ----------
    path : str or Path
        PNG to write.
    title : str
        Figure title.
    quantity : str
        Axis label of the quantity (e.g. ``"CA50"``); values in CAD aTDC.
    cylinder : numpy.ndarray of int
        Cylinder (1..6) of each row.
    pred, meas : numpy.ndarray
        Predicted and measured values of each row, CAD aTDC.
    hold : numpy.ndarray of bool
        Held-out rows (drawn in red; the others grey as training).

    Returns
    -------
    Path
        The written file.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 8), dpi=100)
    FigureCanvasAgg(fig)
    lo = float(np.floor(min(meas.min(), pred.min()))) - 1.0
    hi = float(np.ceil(max(meas.max(), pred.max()))) + 1.0
    for k, c in enumerate(CYLINDERS):
        ax = fig.add_subplot(2, 3, k + 1)
        sel = cylinder == c
        for mask, style in (
            (sel & ~hold, {"color": "0.6", "marker": ".", "label": "training"}),
            (sel & hold, {"color": "tab:red", "marker": "o", "label": "held out"}),
        ):
            ax.plot(meas[mask], pred[mask], linestyle="none", markersize=4, **style)
        ax.plot([lo, hi], [lo, hi], color="tab:blue", linewidth=1.0)
        for off in (-1.0, 1.0):
            ax.plot([lo, hi], [lo + off, hi + off], color="tab:blue", linewidth=1.0, linestyle="--")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_title(f"{chr(ord('a') + k)}) cylinder {c}")
        ax.set_xlabel(f"{quantity} from sweep (CAD aTDC)")
        ax.set_ylabel(f"predicted {quantity} (CAD aTDC)")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.07, top=0.91, wspace=0.3, hspace=0.3)
    out = Path(path)
    fig.savefig(out, metadata={"Software": None})
    return out
