"""Do two ``hil bench`` runs agree? (issue 19: every median within 20 % of the other run's.)

``python -m bench.perf.agree A.json B.json [--tolerance 0.2]`` prints one row per figure both runs have:
each run's median (min..max), the relative difference of the medians, |a - b| / min(a, b), and whether it
is within the tolerance, then the same for the medians of the figure's ratios to the reference operation
(the figure in the machine's own speed of the moment, :mod:`bench.perf.stats`); the last lines count
both and give each run's machine speed: the range of the reference operations' CPU time over every
repeat of the run (the rounds' own and those around each measurement), which says whether the machine
itself held still. Exit 0 when every figure's median agrees, 1 when one does not (the ratios do not
decide it), 2 for a bad file or option.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def relative_difference(a: float, b: float) -> float:
    """|a - b| / min(|a|, |b|): symmetric, the larger of the two ways to state the change (0 when equal)."""
    if a == b:
        return 0.0
    low = min(abs(a), abs(b))
    return float("inf") if low == 0 else abs(a - b) / low


def agreement(a: dict[str, Any], b: dict[str, Any], tolerance: float = 0.2) -> list[dict[str, Any]]:
    """One row per figure id both bench documents hold with a median: its label, unit, both figures and
    the relative difference of the medians, and ``agree`` (within ``tolerance``)."""
    rows = []
    fa, fb = a.get("figures", {}), b.get("figures", {})
    for key, x in fa.items():
        y = fb.get(key)
        if y is None or x.get("median") is None or y.get("median") is None:
            continue
        diff = relative_difference(float(x["median"]), float(y["median"]))
        rx, ry = ((fig.get("ratio") or {}).get("median") for fig in (x, y))
        ratio_diff = None if rx is None or ry is None else relative_difference(float(rx), float(ry))
        rows.append({"id": key, "label": x.get("label", key), "unit": x.get("unit", ""), "a": x, "b": y,
                     "difference": diff, "agree": diff <= tolerance, "ratio_difference": ratio_diff,
                     "ratio_agree": None if ratio_diff is None else ratio_diff <= tolerance})  # fmt: skip
    return rows


def machine_speed(doc: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """Per reference operation, (min, max) CPU us per call over every repeat a bench document holds:
    the rounds' own (``reference_repeats``) and the ones before and after each measurement."""
    seen: dict[str, list[float]] = {}
    for ref in doc.get("reference_repeats", []):
        for name, r in ref.items():
            seen.setdefault(name, []).append(float(r["cpu_us"]))
    for records in doc.get("measures", {}).values():
        for rec in records:
            for name, r in ((rec or {}).get("reference") or {}).items():
                seen.setdefault(name, []).extend(float(r[k]) for k in ("before", "after"))
    return {name: (min(v), max(v)) for name, v in seen.items() if v}


def _speed_line(label: str, doc: dict[str, Any]) -> str:
    ranges = machine_speed(doc)
    if not ranges:
        return f"run {label}: no reference operations recorded"
    text = "; ".join(f"{n} {lo:.2f}..{hi:.2f} us ({hi / lo:.2f}x)" for n, (lo, hi) in ranges.items())
    return f"run {label}: reference operations' CPU time per call over the run: {text}"


def _cell(fig: dict[str, Any]) -> str:
    return f"{fig['median']:.4g} ({fig['min']:.4g}..{fig['max']:.4g})"


def markdown(rows: Sequence[dict[str, Any]], tolerance: float) -> str:
    lines = [
        "| figure | unit | run A median (min..max) | run B median (min..max) | difference "
        f"| within {tolerance:.0%} | ratio difference | within {tolerance:.0%} |",
        "|---|---|---|---|---|---|---|---|",
    ]
    verdict = {True: "yes", False: "**no**", None: "—"}
    for r in rows:
        ratio = "—" if r["ratio_difference"] is None else f"{r['ratio_difference']:.1%}"
        lines.append(
            f"| {r['label']} | {r['unit']} | {_cell(r['a'])} | {_cell(r['b'])} "
            f"| {r['difference']:.1%} | {verdict[r['agree']]} | {ratio} | {verdict[r['ratio_agree']]} |"
        )
    n_ok = sum(r["agree"] for r in rows)
    with_ratio = [r for r in rows if r["ratio_agree"] is not None]
    lines.append("")
    lines.append(f"{n_ok} of {len(rows)} medians within {tolerance:.0%}")
    n_ratio = sum(r["ratio_agree"] for r in with_ratio)
    lines.append(f"{n_ratio} of {len(with_ratio)} ratios within {tolerance:.0%}")
    return "\n".join(lines)


def _load(path: str) -> dict[str, Any]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        kind = type(exc).__name__
        raise SystemExit(f"error: {path}: not a readable hil bench JSON document ({kind})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("figures"), dict):
        raise SystemExit(f"error: {path}: not a hil bench document (no 'figures' object)")
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.perf.agree", description=__doc__.splitlines()[0])
    parser.add_argument("a", metavar="A.json")
    parser.add_argument("b", metavar="B.json")
    parser.add_argument("--tolerance", type=float, default=0.2, help="relative, default 0.2")
    args = parser.parse_args(argv)
    if not 0 < args.tolerance < 10:
        parser.error(f"--tolerance: expected > 0 and < 10, got {args.tolerance:g}")
    try:
        a, b = _load(args.a), _load(args.b)
    except SystemExit as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    rows = agreement(a, b, args.tolerance)
    sys.stdout.write(markdown(rows, args.tolerance) + "\n")
    sys.stdout.write(f"{_speed_line('A', a)}\n{_speed_line('B', b)}\n")
    return 0 if rows and all(r["agree"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
