"""Markdown comparison of scored runs with the paper's figures, and the per-law target verdicts.

One table per case (all laws scored for it): per phase, our max settle cycles over cylinders, our
steady-state error band (min..max over cylinders, CAD) and our overshoot (min..max over cylinders,
CAD), each next to the paper's figure. Then one line per target: met / not met with the numbers.
Scenarios the paper does not have get their own table with the paper's columns empty.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .paper_figures import TABLE12_ERR_STD, TABLE12_NOISE_CAD, TARGETS, case_key, law_key, paper_phase
from .score import clean_json

_DASH = "—"


def _num(value: float | None, digits: int = 2) -> str:
    return _DASH if value is None else f"{value:.{digits}f}"


def _range(lo: float | None, hi: float | None, digits: int = 2) -> str:
    if lo is None or hi is None:
        return _DASH
    return f"{lo:.{digits}f}..{hi:.{digits}f}"


def _phases(doc: dict[str, Any]) -> list[dict[str, Any]]:
    return list(doc.get("summary", {}).get("phases", []))


def targets_met(doc: dict[str, Any]) -> dict[str, bool]:
    """Target verdicts of one metrics document, by its law.

    adaptive: ``settle`` (every phase's max settle cycles not null and <= 10) and ``ss_error``
    (every phase's band within +-0.1 CAD); feedforward: the same with +-1.3 CAD; pid and unknown
    laws: ``{}`` (no target). A phase without a steady-state band fails ``ss_error``; a document
    without phases fails both.
    """
    target = TARGETS.get(law_key(str(doc.get("law", ""))))
    if target is None:
        return {}
    phases = _phases(doc)
    limit, bound = target["settle_cycles_max"], target["ss_err_abs_max"]
    settle = bool(phases) and all(
        p.get("settle_cycles_max") is not None and p["settle_cycles_max"] <= limit for p in phases
    )
    ss = bool(phases) and all(
        p.get("ss_err_min") is not None
        and p.get("ss_err_max") is not None
        and p["ss_err_min"] >= -bound - 1e-9
        and p["ss_err_max"] <= bound + 1e-9
        for p in phases
    )
    return {"settle": settle, "ss_error": ss}


def _paper_ss(fig: Any) -> str:
    if fig is None:
        return _DASH
    if fig.ss_err is not None:
        return _range(*fig.ss_err)
    if fig.ss_err_bound is not None:
        return f"±{fig.ss_err_bound:g}"
    return _DASH


def _target_lines(doc: dict[str, Any]) -> list[str]:
    law = law_key(str(doc.get("law", "")))
    head = f"- {doc.get('scenario', '?')} / {law}:"
    verdicts = targets_met(doc)
    if not verdicts:
        return [f"{head} no target for this law (reported only)"]
    target = TARGETS[law]
    phases = _phases(doc)
    settles = (
        ", ".join(
            f"phase {p['phase']}: {_DASH if p['settle_cycles_max'] is None else p['settle_cycles_max']}"
            for p in phases
        )
        or "no phases"
    )
    bands = (
        ", ".join(f"phase {p['phase']}: {_range(p['ss_err_min'], p['ss_err_max'], 3)}" for p in phases)
        or "no phases"
    )
    word = {True: "met", False: "NOT met"}
    return [
        f"{head} within ±1 CAD in <= {target['settle_cycles_max']:g} cycles after activation and after each "
        f"change: {word[verdicts['settle']]} (max settle cycles {settles})",
        f"{head} steady-state error within ±{target['ss_err_abs_max']:g} CAD: {word[verdicts['ss_error']]} "
        f"(band {bands})",
    ]


def _case_table(docs: list[dict[str, Any]]) -> list[str]:
    lines = [
        "| Law | Phase | Settle cycles (ours, max) | Settle (paper) | SS error (ours) | SS error (paper) "
        "| Overshoot (ours) | Overshoot (paper) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for doc in docs:
        law = law_key(str(doc.get("law", "")))
        for p in _phases(doc):
            fig = paper_phase(str(doc.get("scenario", "")), law, int(p["phase"]))
            paper_settle = (
                _DASH if fig is None or fig.settle_cycles_max is None else f"<= {fig.settle_cycles_max}"
            )
            paper_over = _DASH if fig is None or fig.overshoot is None else _range(*fig.overshoot)
            settle = _DASH if p.get("settle_cycles_max") is None else str(p["settle_cycles_max"])
            lines.append(
                f"| {law} | {p['phase']} | {settle} | {paper_settle} "
                f"| {_range(p.get('ss_err_min'), p.get('ss_err_max'))} | {_paper_ss(fig)} "
                f"| {_range(p.get('overshoot_min'), p.get('overshoot_max'))} | {paper_over} |"
            )
    return lines


def _table12(docs: Iterable[dict[str, Any]]) -> list[str]:
    adaptive = [d for d in docs if law_key(str(d.get("law", ""))) == "adaptive"]
    if not adaptive:
        return []
    lines = [
        "## Whole-run CA50 error std per cylinder (paper Table 12)",
        "",
        f"Paper: adaptive law, Case 2 first operating point, without / with {TABLE12_NOISE_CAD:g} CAD CA50 "
        "noise; std over all controlled cycles, transient included.",
        "",
        "| Scenario | Cylinder | Ours (CAD) | Paper, no noise (CAD) | Paper, with noise (CAD) |",
        "|---|---|---|---|---|",
    ]
    for doc in adaptive:
        stds = doc.get("summary", {}).get("whole_run_err_std", {})
        for cyl, (without, with_noise) in TABLE12_ERR_STD.items():
            ours = stds.get(str(cyl))
            lines.append(
                f"| {doc.get('scenario', '?')} | {cyl} | {_num(ours, 4)} | {without:.4f} | {with_noise:.4f} |"
            )
    return lines + [""]


def paper_report(docs: list[dict[str, Any]]) -> str:
    """Markdown report comparing metrics documents (of :func:`bench.score.score`) with the paper."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for doc in docs:
        scenario = str(doc.get("scenario", ""))
        groups.setdefault(case_key(scenario) or scenario, []).append(doc)
    lines = ["# HIL results vs. the paper", ""]
    lines += [
        "Ours: settle = max over cylinders of fired cycles until |CA50 - ref| <= 1 CAD for the rest of the "
        "phase (— = some cylinder never settles); SS error = min..max over cylinders of CA50 - ref in the "
        "last 2 s of the phase (CAD); overshoot = min..max over cylinders (CAD).",
        "",
    ]
    for key in sorted(groups):
        title = f"Case {key[4:]}" if case_key(key) == key else f"Scenario {key} (not in the paper)"
        lines += [f"## {title}", ""]
        lines += _case_table(groups[key])
        lines += ["", "Targets:", ""]
        for doc in groups[key]:
            lines += _target_lines(doc)
        lines.append("")
    lines += _table12(docs)
    return "\n".join(lines).rstrip() + "\n"


def write_paper(docs: list[dict[str, Any]], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``paper.json`` (the list of metrics documents, rounded, no NaN) and ``paper.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = out / "paper.json", out / "paper.md"
    json_path.write_text(json.dumps(clean_json(docs), indent=2, allow_nan=False) + "\n")
    md_path.write_text(paper_report(docs))
    return json_path, md_path
