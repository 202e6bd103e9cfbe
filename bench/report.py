"""Markdown comparison of scored runs with the paper's figures, and the per-law target verdicts.

ONE table of every case, law and phase (score v2, :mod:`bench.metrics`; over the six cylinders):
cycles to enter and stay within +-1 CAD (the paper's settle), +-0.5 and +-0.1 CAD (max; "never" when
some cylinder never does), the steady-state error band (min..max) and the largest steady-state std
over the last 2 s, the overshoot (min..max), the peak |error| and the integral of |error| (max),
each of ours next to the paper's published figure where the paper has one (— where it has none),
and the paper's figure and table the row is compared with. Then one line per target: met / not met
with the numbers. Scenarios the paper does not have come last with the paper's columns empty.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .metrics import PAPER_BAND_CAD, TIGHT_BANDS_CAD, settle_key
from .paper_figures import (
    PEAK_BELOW,
    TABLE12_ERR_STD,
    TABLE12_NOISE_CAD,
    TARGETS,
    PhaseFigures,
    case_key,
    law_key,
    paper_phase,
    paper_source,
)  # fmt: skip
from .score import clean_json

_DASH = "—"
NEVER = "never"  #: a settle cell when some cylinder never enters and stays in the band


def _num(value: float | None, digits: int = 2) -> str:
    return _DASH if value is None else f"{value:.{digits}f}"


def _range(lo: float | None, hi: float | None, digits: int = 2) -> str:
    if lo is None or hi is None:
        return _DASH
    return f"{lo:.{digits}f}..{hi:.{digits}f}"


def settle_cell(phase: dict[str, Any], key: str) -> str:
    """A phase summary's settle cycles ``key`` as a table cell: the number, ``never`` when it is null,
    — when the summary does not have it (a document of an older score)."""
    if key not in phase:
        return _DASH
    return NEVER if phase[key] is None else str(phase[key])


def _phases(doc: dict[str, Any]) -> list[dict[str, Any]]:
    return list(doc.get("summary", {}).get("phases", []))


def targets_met(doc: dict[str, Any]) -> dict[str, bool]:
    """Target verdicts of one metrics document, by its law.

    adaptive: ``settle`` (every phase's max settle cycles not null and <= 10) and ``ss_error``
    (every phase's band within +-0.1 CAD); feedforward: the same with +-1.3 CAD; hybrid: +-1 CAD in
    <= 5 cycles, ``settle_0p5`` (+-0.5 CAD in <= 10 cycles) and +-0.1 CAD; pid and unknown laws:
    ``{}`` (no target). A phase without a steady-state band fails ``ss_error``; a document without
    phases fails every verdict.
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
    verdicts = {"settle": settle, "ss_error": ss}
    if "settle_cycles_0p5_max" in target:
        limit_0p5 = target["settle_cycles_0p5_max"]
        verdicts["settle_0p5"] = bool(phases) and all(
            p.get("settle_cycles_0p5_max") is not None and p["settle_cycles_0p5_max"] <= limit_0p5
            for p in phases
        )
    return verdicts


def peak_verdicts(docs: list[dict[str, Any]]) -> list[tuple[str, str, str, int, float, float, bool]]:
    """For each (law, reference) of :data:`PEAK_BELOW` and each case both ran: (case, law, reference,
    phase, law's peak, reference's peak, law's peak below the reference's) for every phase >= 1 (after
    a change), from the phase summaries' ``peak_err_max`` (CAD)."""
    by_key = {(str(d.get("scenario", "")), law_key(str(d.get("law", "")))): d for d in docs}
    out = []
    for law, ref in PEAK_BELOW:
        for (case, name), doc in sorted(by_key.items(), key=lambda kv: kv[0]):
            other = by_key.get((case, ref))
            if name != law or other is None:
                continue
            ref_peaks = {p["phase"]: p.get("peak_err_max") for p in _phases(other)}
            for p in _phases(doc):
                ours, theirs = p.get("peak_err_max"), ref_peaks.get(p["phase"])
                if p["phase"] < 1 or ours is None or theirs is None:
                    continue
                out.append((case, law, ref, int(p["phase"]), float(ours), float(theirs), ours < theirs))
    return out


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
    lines = [
        f"{head} within ±1 CAD in <= {target['settle_cycles_max']:g} cycles after activation and after each "
        f"change: {word[verdicts['settle']]} (max settle cycles {settles})",
    ]
    if "settle_0p5" in verdicts:
        settles_0p5 = ", ".join(
            f"phase {p['phase']}: {settle_cell(p, 'settle_cycles_0p5_max')}" for p in phases
        ) or "no phases"
        lines.append(
            f"{head} within ±0.5 CAD in <= {target['settle_cycles_0p5_max']:g} cycles after activation and "
            f"after each change: {word[verdicts['settle_0p5']]} (max settle cycles {settles_0p5})"
        )
    lines.append(
        f"{head} steady-state error within ±{target['ss_err_abs_max']:g} CAD: {word[verdicts['ss_error']]} "
        f"(band {bands})"
    )
    return lines


def _paper_peak(fig: PhaseFigures | None) -> str:
    if fig is None:
        return _DASH
    if fig.transient_err is not None:
        return f"{max(abs(v) for v in fig.transient_err):.2f} ({_range(*fig.transient_err)})"
    if fig.peak_err_bound is not None:
        return f"< {fig.peak_err_bound:g}"
    return _DASH


#: The one table's header (ours next to the paper's where it publishes the figure).
TABLE_HEADER = (
    f"| Case | Law | Phase | ±{PAPER_BAND_CAD:g} CAD cycles | Paper | "
    + " | ".join(f"±{b:g} CAD cycles" for b in TIGHT_BANDS_CAD)
    + " | SS error (CAD) | Paper | SS std (CAD) | Overshoot (CAD) | Paper | Peak \\|e\\| (CAD) | Paper "
    "| IAE (CAD·cycles) | Paper source |"
)


def _case_label(scenario: str) -> str:
    key = case_key(scenario)
    return f"Case {key[4:]}" if key is not None else f"{scenario} (not in the paper)"


def _table_row(doc: dict[str, Any], p: dict[str, Any]) -> str:
    scenario = str(doc.get("scenario", ""))
    law = law_key(str(doc.get("law", "")))
    fig = paper_phase(scenario, law, int(p["phase"]))
    paper_settle = _DASH if fig is None or fig.settle_cycles_max is None else f"<= {fig.settle_cycles_max}"
    paper_over = _DASH if fig is None or fig.overshoot is None else _range(*fig.overshoot)
    tight = " | ".join(settle_cell(p, settle_key(b) + "_max") for b in TIGHT_BANDS_CAD)
    cells = [
        _case_label(scenario), law, str(p["phase"]),
        settle_cell(p, "settle_cycles_max"), paper_settle, tight,
        _range(p.get("ss_err_min"), p.get("ss_err_max")), _paper_ss(fig), _num(p.get("err_std_max"), 3),
        _range(p.get("overshoot_min"), p.get("overshoot_max")), paper_over,
        _num(p.get("peak_err_max")), _paper_peak(fig),
        _num(p.get("iae_max"), 1), paper_source(scenario, law) or _DASH,
    ]  # fmt: skip
    return "| " + " | ".join(cells) + " |"


def _order(doc: dict[str, Any]) -> tuple[bool, str]:
    """Sort key: the paper's cases first (by case), then other scenarios by name; stable per law."""
    scenario = str(doc.get("scenario", ""))
    key = case_key(scenario)
    return key is None, key or scenario


def results_table(docs: list[dict[str, Any]]) -> list[str]:
    """The one table (markdown lines) of every document's phases, the paper's cases first, in order."""
    ordered = sorted(docs, key=_order)
    lines = [TABLE_HEADER, "|" + "---|" * TABLE_HEADER.count(" | ") + "---|"]
    for doc in ordered:
        lines += [_table_row(doc, p) for p in _phases(doc)]
    return lines


def _table12(docs: Iterable[dict[str, Any]]) -> list[str]:
    """Whole-run std per cylinder of every law's Case 2 run, the paper's Table 12 beside the adaptive law."""
    case2 = [d for d in docs if case_key(str(d.get("scenario", ""))) == "case2"]
    if not case2:
        return []
    lines = [
        "## Whole-run CA50 error std per cylinder (paper Table 12)",
        "",
        f"Paper (Table 12): adaptive law, Case 2 first operating point only (10 s), without / with "
        f"{TABLE12_NOISE_CAD:g} CAD CA50 noise; std over all controlled cycles, transient included. Ours: "
        "the whole 20-s Case 2 run (both operating points) of each law; `hil studies` runs Table 12's own "
        "setting.",
        "",
        "| Scenario | Law | Cylinder | Ours (CAD) | Paper, no noise (CAD) | Paper, with noise (CAD) |",
        "|---|---|---|---|---|---|",
    ]
    for doc in case2:
        law = law_key(str(doc.get("law", "")))
        stds = doc.get("summary", {}).get("whole_run_err_std", {})
        for cyl, (without, with_noise) in TABLE12_ERR_STD.items():
            paper = f"{without:.4f} | {with_noise:.4f}" if law == "adaptive" else f"{_DASH} | {_DASH}"
            ours = _num(stds.get(str(cyl)), 4)
            lines.append(f"| {doc.get('scenario', '?')} | {law} | {cyl} | {ours} | {paper} |")
    return lines + [""]


def paper_report(docs: list[dict[str, Any]]) -> str:
    """Markdown report comparing metrics documents (of :func:`bench.score.score`) with the paper."""
    lines = ["# HIL results vs. the paper", ""]
    lines += [
        "Ours, over the six cylinders (score v2, bench/metrics.py): cycles until |CA50 - ref| stays within "
        "the band for the rest of the phase (max; never = some cylinder never does), from activation "
        "(phase 0) or the change; SS error = min..max of CA50 - ref in the last 2 s of the phase and SS std "
        "the largest per-cylinder std there; overshoot = max |error| after first entering ±1 CAD "
        "(min..max); peak = max |error| after the change; IAE = sum of |error| over the phase's cycles "
        "(max). Paper: the figure the paper publishes for the row (— = none), from the figure and table "
        "named in the last column.",
        "",
    ]
    lines += results_table(docs)
    lines += ["", "Targets:", ""]
    for doc in sorted(docs, key=_order):
        lines += _target_lines(doc)
    for case, law, ref, phase, ours, theirs, below in peak_verdicts(docs):
        verdict = "met" if below else "NOT met"
        lines.append(
            f"- {case} / {law}: peak |error| after the change of phase {phase} below {ref}'s: {verdict} "
            f"({ours:.2f} vs {theirs:.2f} CAD)"
        )
    lines.append("")
    lines += _table12(docs)
    return "\n".join(lines).rstrip() + "\n"


def write_paper(docs: list[dict[str, Any]], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``paper.json`` (the list of metrics documents, rounded, no NaN) and ``paper.md`` (of the
    rounded documents)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = out / "paper.json", out / "paper.md"
    rounded = clean_json(docs)  # the report shows what paper.json holds (so `hil compare` agrees with it)
    json_path.write_text(json.dumps(rounded, indent=2, allow_nan=False) + "\n")
    md_path.write_text(paper_report(rounded))
    return json_path, md_path
