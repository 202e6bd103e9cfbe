"""``hil compare DIR...``: the paper's cases side by side across several ``hil paper`` runs.

Each DIR holds a ``paper.json`` (from ``hil paper --out DIR``, e.g. one per engine or per controller
model). One row per case, law and phase: per run, the score v2 figures over the cylinders
(:mod:`bench.metrics`): the max cycles to enter and stay within +-1 CAD (the paper's settle), +-0.5 and
+-0.1 CAD ("never" = some cylinder never does), the steady-state error band (min..max, CAD), the
largest steady-state std (CAD), the largest overshoot, peak |error| (CAD) and integral of |error|
(CAD x cycles); then whether the law's paper targets are met in that run (settle <= 10 cycles, steady
state within +-0.1 CAD adaptive / +-1.3 CAD feedforward). A ``paper.json`` of the older score (no
v2 keys) shows — in the columns it does not have.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .metrics import TIGHT_BANDS_CAD, settle_key
from .report import _DASH, _num, _range, settle_cell, targets_met


class CompareError(ValueError):
    """A run directory has no readable ``paper.json``; one line naming it."""


def load_paper(run_dir: str | Path) -> list[dict[str, Any]]:
    """The metrics documents of one ``hil paper`` run.

    :raises CompareError: missing or unreadable ``paper.json``, or not a list of metrics documents.
    """
    path = Path(run_dir) / "paper.json"
    try:
        docs = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CompareError(f"{path}: missing (run `hil paper --out {run_dir}` first)") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise CompareError(f"{path}: unreadable ({exc})") from None
    if not isinstance(docs, list) or not all(isinstance(d, dict) and "summary" in d for d in docs):
        raise CompareError(f"{path}: expected a list of metrics documents (from `hil paper`)")
    return docs


#: What a cell holds, in order (the table's legend).
CELL_LEGEND = (
    "settle cycles ±1 / ±0.5 / ±0.1 CAD (max over cylinders; never = some cylinder never stays inside) · "
    "steady-state error min..max (CAD) · steady-state std (max, CAD) · overshoot (max, CAD) · "
    "peak |error| (max, CAD) · IAE (max, CAD x cycles)"
)


def _cell(phase: dict[str, Any] | None) -> str:
    if phase is None:
        return _DASH
    settles = " / ".join(
        settle_cell(phase, key)
        for key in ["settle_cycles_max", *(settle_key(b) + "_max" for b in TIGHT_BANDS_CAD)]
    )
    parts = [
        settles,
        _range(phase.get("ss_err_min"), phase.get("ss_err_max")),
        _num(phase.get("err_std_max"), 3),
        _num(phase.get("overshoot_max")),
        _num(phase.get("peak_err_max")),
        _num(phase.get("iae_max"), 1),
    ]
    return " · ".join(parts)


def _verdict(doc: dict[str, Any] | None) -> str:
    if doc is None:
        return _DASH
    met = targets_met(doc)
    if not met:
        return "(no target)"
    return "met" if all(met.values()) else "NOT met (" + ", ".join(k for k, v in met.items() if not v) + ")"


def compare_markdown(labels: Sequence[str], runs: Sequence[list[dict[str, Any]]]) -> str:
    """A markdown table of ``runs`` (each a list of metrics documents), columns headed by ``labels``."""
    index = [{(d["scenario"], d["law"]): d for d in docs} for docs in runs]
    keys: list[tuple[str, str]] = []
    for docs in runs:
        keys += [(d["scenario"], d["law"]) for d in docs if (d["scenario"], d["law"]) not in keys]
    head = "| case | law | phase | " + " | ".join(labels) + " |"
    lines = [
        f"Per run: {CELL_LEGEND}; last row per case and law: the paper's targets.",
        "",
        head,
        "|---|---|---|" + "---|" * len(labels),
    ]
    for scenario, law in keys:
        docs = [ix.get((scenario, law)) for ix in index]
        n_phases = max(len(d["summary"].get("phases", [])) for d in docs if d is not None)
        for p in range(n_phases):
            cells = []
            for d in docs:
                phases = d["summary"].get("phases", []) if d is not None else []
                cells.append(_cell(phases[p] if p < len(phases) else None))
            lines.append(f"| {scenario} | {law} | {p} | " + " | ".join(cells) + " |")
        lines.append(f"| {scenario} | {law} | targets | " + " | ".join(_verdict(d) for d in docs) + " |")
    return "\n".join(lines) + "\n"


def compare(run_dirs: Sequence[str | Path], labels: Sequence[str] | None = None) -> str:
    """Load every run and return the markdown table (labels default to the directory names).

    :raises CompareError: a run without a readable ``paper.json``, or labels that do not match.
    """
    if not run_dirs:
        raise CompareError("expected at least one run directory")
    if labels is not None and len(labels) != len(run_dirs):
        raise CompareError(f"--labels: expected {len(run_dirs)} labels, got {len(labels)}")
    runs = [load_paper(d) for d in run_dirs]
    return compare_markdown(list(labels) if labels else [Path(d).name for d in run_dirs], runs)
