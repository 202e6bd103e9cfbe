"""Scores over a whole run, for drive cycles: how well CA50 follows a moving reference over minutes.

From a bus log loaded by :func:`bench.score.load_run` (one decoder, :mod:`bench.buslog`), per cylinder,
over its controlled fired cycles (the score's rule: from the cylinder's first Commanded SOI on; unfired
cycles ignored), with ``e = CA50 - reference`` in CAD:

``iae_cad_s``
    integral of ``|e|`` over simulated time (trapezoid over the cycles' times), CAD s.
``mean_abs_err_cad``
    mean of ``|e|`` over the cycles, CAD.
``within_1cad``
    share of the cycles with ``|e| <= 1 CAD`` (the settling band of :mod:`bench.score`), 0..1.
``worst_err_cad``, ``worst_t_s``
    the largest excursion ``e`` (signed, largest ``|e|``), CAD, and when it happened, s.
``cycles``
    how many cycles were scored.

``all`` pools the cylinders: the IAE and mean |e| averaged over cylinders, the share over every cycle,
the worst excursion of any cylinder.

    python -m bench.cycle_score RUN_DIR|LOG [RUN_DIR|LOG ...] [--json FILE]

prints one table row per run (law and scenario from ``run.json`` next to the log).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .buslog import LogFileError
from .nodes import LOG_NAME
from .score import BAND_CAD, RunData, clean_json, load_run

__all__ = ["cycle_score", "main"]

_EPS = 1e-9  #: CA50 is quantised to 0.01 CAD on the wire; the band comparison allows for it


def _cylinder(t: np.ndarray, e: np.ndarray, band: float) -> dict[str, Any]:
    if e.size == 0:
        return {"cycles": 0, "iae_cad_s": None, "mean_abs_err_cad": None, "within_1cad": None,
                "worst_err_cad": None, "worst_t_s": None}  # fmt: skip
    worst = int(np.argmax(np.abs(e)))
    return {
        "cycles": int(e.size),
        "iae_cad_s": float(np.trapezoid(np.abs(e), t)) if e.size > 1 else 0.0,
        "mean_abs_err_cad": float(np.mean(np.abs(e))),
        "within_1cad": float(np.mean(np.abs(e) <= band + _EPS)),
        "worst_err_cad": float(e[worst]),
        "worst_t_s": float(t[worst]),
    }


def cycle_score(run: RunData, band_cad: float = BAND_CAD) -> dict[str, dict[str, Any]]:
    """Per cylinder (``"1"`` .. ``"6"``) and ``"all"``: the whole-run scores of the module docstring."""
    out: dict[str, dict[str, Any]] = {}
    pooled: list[np.ndarray] = []
    for cyl, series in run.cylinders.items():
        mask = series.controlled()
        e = series.error[mask]
        out[str(cyl)] = _cylinder(series.time_s[mask], e, band_cad)
        pooled.append(e)
    scored = [v for v in out.values() if v["cycles"]]
    allc = np.concatenate(pooled) if pooled else np.zeros(0)
    worst = max(scored, key=lambda v: abs(v["worst_err_cad"]), default=None)
    out["all"] = {
        "cycles": int(allc.size),
        "iae_cad_s": float(np.mean([v["iae_cad_s"] for v in scored])) if scored else None,
        "mean_abs_err_cad": float(np.mean([v["mean_abs_err_cad"] for v in scored])) if scored else None,
        "within_1cad": float(np.mean(np.abs(allc) <= band_cad + _EPS)) if allc.size else None,
        "worst_err_cad": worst["worst_err_cad"] if worst else None,
        "worst_t_s": worst["worst_t_s"] if worst else None,
    }
    return out


def _log_of(path: Path) -> tuple[Path, dict[str, Any]]:
    log = path / LOG_NAME if path.is_dir() else path
    meta_path = log.parent / "run.json"
    meta = json.loads(meta_path.read_text(encoding="utf-8")) if meta_path.is_file() else {}
    return log, meta


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.cycle_score", description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR|LOG")
    parser.add_argument("--json", metavar="FILE", help="also write every score as JSON")
    args = parser.parse_args(argv)
    docs = []
    lines = [
        "| scenario | law | cycles | IAE (CAD s, mean over cyl.) | mean abs error (CAD) | within +-1 CAD "
        "| worst excursion (CAD, at s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for given in args.runs:
        try:
            log, meta = _log_of(Path(given))
            if not log.is_file():
                raise LogFileError(f"{given}: no such log (or run directory with {LOG_NAME})")
            scores = cycle_score(load_run(log))
        except (LogFileError, ValueError, OSError) as exc:
            sys.stderr.write(f"error: {exc}\n")
            return 2
        a = scores["all"]
        scenario, law = meta.get("scenario", "-"), meta.get("law", "-")
        docs.append({"run": str(given), "scenario": scenario, "law": law, "scores": scores})
        if a["cycles"] == 0:
            lines.append(f"| {scenario} | {law} | 0 | - | - | - | - |")
            continue
        lines.append(
            f"| {scenario} | {law} | {a['cycles']} | {a['iae_cad_s']:.1f} | {a['mean_abs_err_cad']:.3f} | "
            f"{100 * a['within_1cad']:.1f} % | {a['worst_err_cad']:+.2f} at {a['worst_t_s']:.1f} |"
        )
    sys.stdout.write("\n".join(lines) + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(clean_json(docs), indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
