"""The campaign report: ``DIR/report.md`` and ``DIR/plots/*.png`` from the results table.

- **Distributions per law**: for every numeric per-phase per-cylinder field of the score (taken from the
  table as :func:`bench.score.score` wrote it, whatever fields it has), plus ``ss_abs_err`` =
  max(|ss_err_min|, |ss_err_max|) (CAD) when the score has the steady-state band: median, 95th
  percentile and max per law, and a box plot per field (``plots/FIELD.png``). Rows that never settle
  (a ``settle_cycles*`` field null) are counted, not plotted.
- **Worst 10 runs**: ranked by the run's worst ``ss_abs_err`` over cylinders and phases (a run with a
  cylinder that never settles first), each with the ``hil run`` command that repeats it alone (its files
  are written to ``DIR/repro/RUN_ID/``). Failed runs are listed with their error and command.
- **Robustness maps**: for every sensor bias and noise key the campaign varies, per law, the run's worst
  ``ss_abs_err`` (bias keys; the paper's Table 11 looks at the same sensor errors) or its mean
  ``whole_run_err_std`` over cylinders (noise keys; the paper's Table 12 metric) in bins of the key:
  median and 95th percentile over the runs in each bin, and a scatter plot (``plots/robust_KEY.png``).
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from bench.nodes import LAW_NAMES

from .results import ResultStore
from .runner import reproduce_command
from .spec import BIAS_LIMITS, NOISE_LIMITS, RunParams, is_number, reproduce_files

__all__ = ["metric_fields", "write_report"]

#: Columns that describe a run or a row's place, never a score.
_NOT_METRICS = {"run", "draw", "seed", "wall_s", "phase", "cylinder", "cycle_cycles"}
WORST_N = 10
_MAX_BINS = 6


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def metric_fields(rows: list[dict[str, Any]]) -> list[str]:
    """The score's numeric fields in the table (every column that is not a run parameter)."""
    run_cols = {c for c in (rows[0] if rows else {}) if c.startswith(("bias_", "noise_"))} | _NOT_METRICS
    fields: list[str] = []
    for row in rows:
        for key, value in row.items():
            if key not in fields and key not in run_cols and is_number(value):
                fields.append(key)
    if "ss_err_min" in fields and "ss_err_max" in fields and "ss_abs_err" not in fields:
        fields.insert(fields.index("ss_err_max") + 1, "ss_abs_err")
    return fields


def _with_ss_abs(row: dict[str, Any]) -> dict[str, Any]:
    lo, hi = row.get("ss_err_min"), row.get("ss_err_max")
    ss = max(abs(lo), abs(hi)) if is_number(lo) and is_number(hi) else None
    return {**row, "ss_abs_err": ss}


def _stats(values: list[float]) -> tuple[float | None, float | None, float | None]:
    if not values:
        return None, None, None
    a = np.asarray(values, dtype=float)
    return float(np.median(a)), float(np.percentile(a, 95)), float(a.max())


def _box_plot(path: Path, field: str, by_law: dict[str, list[float]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = [law for law, v in by_law.items() if v]
    fig, ax = plt.subplots(figsize=(1.6 * max(3, len(laws)) + 1.5, 3.6))
    ax.boxplot([by_law[law] for law in laws], tick_labels=laws, showfliers=True)
    ax.set_ylabel(field)
    ax.set_title(f"{field} per law (every run, cylinder and phase)")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _scatter(path: Path, key: str, metric: str, by_law: dict[str, list[tuple[float, float]]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for law, points in by_law.items():
        if points:
            xs, ys = zip(*points, strict=True)
            ax.scatter(xs, ys, s=12, alpha=0.7, label=law)
    ax.set_xlabel(key)
    ax.set_ylabel(metric)
    ax.set_title(f"{metric} vs {key} (one point per run)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _per_run(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per run id: its columns (first row), worst ss_abs_err, whether a row never settles, the max
    settle, mean whole_run_err_std."""
    runs: dict[str, dict[str, Any]] = {}
    for row in rows:
        r = runs.setdefault(row["run_id"], {"row": row, "ss": [], "never": False, "settle": [], "std": []})
        if row.get("status") != "ok":
            continue
        if is_number(row.get("ss_abs_err")):
            r["ss"].append(row["ss_abs_err"])
        if "settle_cycles" in row:
            if row["settle_cycles"] is None:
                r["never"] = True
            elif is_number(row["settle_cycles"]):
                r["settle"].append(row["settle_cycles"])
        if is_number(row.get("whole_run_err_std")):
            r["std"].append(row["whole_run_err_std"])
    for r in runs.values():
        r["worst_ss"] = max(r["ss"]) if r["ss"] else None
        r["max_settle"] = max(r["settle"]) if r["settle"] else None
        r["mean_std"] = float(np.mean(r["std"])) if r["std"] else None
    return runs


def _bins(values: list[float]) -> list[tuple[float, float]]:
    distinct = sorted(set(values))
    if len(distinct) <= _MAX_BINS:
        return [(v, v) for v in distinct]
    edges = np.linspace(min(values), max(values), _MAX_BINS + 1)
    return [(float(edges[i]), float(edges[i + 1])) for i in range(_MAX_BINS)]


def _in_bin(value: float, lo: float, hi: float, last: bool) -> bool:
    return lo <= value <= hi if (last or lo == hi) else lo <= value < hi


def _robustness(lines: list[str], plots: Path, runs: dict[str, dict[str, Any]], laws: list[str]) -> None:
    ok = [r for r in runs.values() if r["row"].get("status") == "ok"]
    keys = [f"bias_{k}" for k in BIAS_LIMITS] + [f"noise_{k}" for k in NOISE_LIMITS]
    varied = [k for k in keys if len({r["row"].get(k) for r in ok}) > 1]
    if not varied:
        lines += ["No sensor bias or noise is varied in this campaign: no robustness map.", ""]
        return
    for key in varied:
        if key.startswith("bias_"):
            metric, value_of = "worst ss_abs_err (CAD)", "worst_ss"
        else:
            metric, value_of = "mean whole_run_err_std (CAD)", "mean_std"
        points = {law: [(r["row"][key], r[value_of]) for r in ok if r["row"]["law"] == law
                        and is_number(r[value_of])] for law in laws}  # fmt: skip
        values = [r["row"][key] for r in ok]
        bins = _bins(values)
        lines += [f"### {metric} vs {key}", "", "median / 95th percentile over the runs in a bin (runs)", ""]
        lines += ["| " + key + " | " + " | ".join(laws) + " |", "|---|" + "---|" * len(laws)]
        for i, (lo, hi) in enumerate(bins):
            label = f"{lo:g}" if lo == hi else f"{lo:.3g} .. {hi:.3g}"
            cells = []
            for law in laws:
                ys = [y for x, y in points[law] if _in_bin(x, lo, hi, i == len(bins) - 1)]
                med, p95, _ = _stats(ys)
                cells.append(f"{_fmt(med)} / {_fmt(p95)} ({len(ys)})" if ys else "-")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        name = f"robust_{key}.png"
        _scatter(plots / name, key, metric, points)
        lines += ["", f"![{metric} vs {key}](plots/{name})", ""]


def write_report(out_dir: str | Path, runs: list[RunParams], campaign_file: str | Path) -> Path:
    """Write ``report.md`` and the plots from ``out_dir``'s results; the report's path.

    :param runs: the campaign's plan (for the reproduce commands and the run count).
    """
    out = Path(out_dir)
    import json

    fmt = json.loads((out / "campaign.json").read_text(encoding="utf-8"))["format"]
    rows = [_with_ss_abs(r) for r in ResultStore(out, fmt).read_all()]
    plots = out / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    plan = {r.run_id: r for r in runs}
    per_run = _per_run(rows)
    present = {r["row"]["law"] for r in per_run.values()}
    laws = [law for law in LAW_NAMES if law in present] + sorted(present - set(LAW_NAMES))
    failed = [r for r in per_run.values() if r["row"].get("status") != "ok"]
    ok_rows = [r for r in rows if r.get("status") == "ok"]
    lines = [
        f"# Campaign `{campaign_file}`",
        "",
        f"{len(per_run)} of {len(runs)} planned runs in the table ({len(failed)} failed), "
        f"{len(ok_rows)} rows (run x cylinder x phase); laws: {', '.join(laws)}. Results: `{fmt}` table "
        f"`results.{fmt}`.",
        "",
        "## Distributions per law",
        "",
        "Every run, cylinder and phase; median / 95th percentile / max. Fields as the score gives them "
        "(bench/score.py); ss_abs_err = max(|ss_err_min|, |ss_err_max|).",
        "",
    ]
    fields = metric_fields(ok_rows)
    lines += ["| field | " + " | ".join(laws) + " |", "|---|" + "---|" * len(laws)]
    for field in fields:
        by_law: dict[str, list[float]] = defaultdict(list)
        for row in ok_rows:
            if is_number(row.get(field)):
                by_law[row["law"]].append(float(row[field]))
        cells = ["{} / {} / {}".format(*(_fmt(v) for v in _stats(by_law[law]))) for law in laws]
        lines.append(f"| {field} | " + " | ".join(cells) + " |")
        _box_plot(plots / f"{field}.png", field, {law: by_law[law] for law in laws})
    for key in [k for k in (ok_rows[0] if ok_rows else {}) if k.startswith("settle_cycles")]:
        never = {law: sum(r["law"] == law and r[key] is None for r in ok_rows) for law in laws}
        lines.append(f"| {key}: never settles (rows) | " + " | ".join(str(never[law]) for law in laws) + " |")
    lines += [""] + [f"![{f}](plots/{f}.png)" for f in fields] + [""]

    ranked = sorted(
        (r for r in per_run.values() if r["row"].get("status") == "ok"),
        key=lambda r: (not r["never"], -(r["worst_ss"] if r["worst_ss"] is not None else math.inf)),
    )[:WORST_N]
    lines += [
        f"## Worst {len(ranked)} runs", "",
        "By the worst ss_abs_err over cylinders and phases (runs with a cylinder that never settles first). "
        "Each command repeats the run alone.", "",
        "| # | run | scenario | law | engine | seed | bias, noise | worst ss_abs_err | max settle | command"
        " |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for rank, r in enumerate(ranked, 1):
        row = r["row"]
        settle = "never" if r["never"] else _fmt(r["max_settle"], 0)
        cells = [rank, row["run"], row["scenario"], row["law"], row["engine"], row["seed"], _conditions(row),
                 _fmt(r["worst_ss"]), settle, _command(plan, row, out)]  # fmt: skip
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    if failed:
        lines += ["", f"### Failed runs ({len(failed)})", "", "| run | scenario | law | error | command |",
                  "|---|---|---|---|---|"]  # fmt: skip
        for r in failed[:20]:
            row = r["row"]
            error = str(row.get("error")).replace("|", "\\|")
            cells = [row["run"], row["scenario"], row["law"], error, _command(plan, row, out)]
            lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    lines += ["", "## Robustness maps", ""]
    _robustness(lines, plots, per_run, laws)
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _conditions(row: dict[str, Any]) -> str:
    keys = [k for k in row if k.startswith(("bias_", "noise_"))]
    parts = [f"{k}={row[k]:g}" for k in keys if is_number(row[k]) and row[k]]
    if row.get("faults"):
        parts.append("faults")
    return ", ".join(parts) or "-"


def _command(plan: dict[str, RunParams], row: dict[str, Any], out: Path) -> str:
    run = plan.get(row["run_id"])
    if run is None:
        return "(not in the campaign file any more)"
    directory = out / "repro" / run.run_id
    reproduce_files(run, directory)
    return f"`{reproduce_command(run, directory)}`"
