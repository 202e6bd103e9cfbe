"""The figures of ``hil bench``, their goals (issue 19 / README), and the Markdown table.

A figure is read from one measurement's per-round records (:func:`collect`) and summarised over the rounds
(:func:`bench.perf.stats.summarise`): median, min, max, and the median of its per-round ratios to the
reference operation (:func:`bench.perf.stats.cost_in_reference_ops`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from controller.modes import LawName

from .stats import Kind, cost_in_reference_ops, meets, summarise

#: The controller's laws (its own list, ``controller/modes.py``), as ``bench_controller.py`` runs them.
LAWS = tuple(law.value for law in LawName)


@dataclass(frozen=True)
class FigureDef:
    """One row of the figures table.

    :param measure: the measurement's key in the bench document (e.g. ``realtime/hub/1200``).
    :param field: the figure's name in that measurement's records.
    :param kind: ``time_ms`` (lower is better) or ``rate`` (per wall second, higher is better).
    :param reference: the reference operation its ratio is taken against (its CPU time measured around
        the same repeat, else in the same round: the machine's speed without the load of the moment, see
        :mod:`bench.perf.stats`).
    """

    id: str
    label: str
    measure: str
    field: str
    unit: str
    kind: Kind
    reference: str
    goal: float | None = None
    op: str = "<="
    cpu: bool = False  #: a CPU-time figure (not wall time)


def definitions(transports: Sequence[str], speeds: Sequence[float]) -> list[FigureDef]:
    """Every figure the bench reports, goals first where a figure has one."""
    out: list[FigureDef] = []
    for tr in transports:
        for n in speeds:
            s = f"{n:g}"
            rt = f"realtime/{tr}/{s}"
            out.append(FigureDef(
                f"loop_latency_p99/{tr}/{s}", f"loop latency COMBUSTION -> SOI_CMD p99, {tr}, {s} rpm", rt,
                "loop_latency_p99_ms", "ms", "time_ms", "virtual_bus", 1.0 if n >= 2100 else 0.5,
            ))  # fmt: skip
            for what, name in (("cyclic", "cyclic frames"), ("combustion", "COMBUSTION")):
                out.append(FigureDef(
                    f"lateness_{what}_p99/{tr}/{s}", f"realtime lateness p99, {name}, {tr}, {s} rpm", rt,
                    f"lateness_{what}_p99_ms", "ms", "time_ms", "virtual_bus", 0.5,
                ))  # fmt: skip
        for n in speeds:
            s = f"{n:g}"
            out.append(FigureDef(
                f"lockstep_speedup/{tr}/{s}", f"lockstep over the bus ({tr}), {s} rpm", f"lockstep/{tr}/{s}",
                "speedup", "x", "rate", "virtual_bus", 50.0 if n == 1200 else None, ">=",
            ))  # fmt: skip
    for n in speeds:
        s = f"{n:g}"
        out.append(FigureDef(
            f"plant_speedup/{s}", f"plant alone, {s} rpm", f"plant/{s}", "speedup", "x", "rate",
            "cantools_codec", 200.0 if n == 1200 else None, ">=",
        ))  # fmt: skip
    for law in LAWS:
        out.append(FigureDef(
            f"controller_p99/{law}", f"controller processing per COMBUSTION frame p99, {law}", "controller",
            f"{law}_p99_ms", "ms", "time_ms", "cantools_codec", 0.2,
        ))  # fmt: skip
    # figures without a goal: what the goals are made of
    for tr in transports:
        for n in speeds:
            s = f"{n:g}"
            out.append(FigureDef(
                f"loop_latency_p50/{tr}/{s}", f"loop latency p50, {tr}, {s} rpm", f"realtime/{tr}/{s}",
                "loop_latency_p50_ms", "ms", "time_ms", "virtual_bus",
            ))  # fmt: skip
        for n in speeds:
            s = f"{n:g}"
            out.append(FigureDef(
                f"lockstep_cpu/{tr}/{s}", f"lockstep over the bus ({tr}): CPU of nodes + hub per "
                f"simulated s, {s} rpm", f"lockstep/{tr}/{s}", "cpu_ms_per_sim_s", "ms", "time_ms",
                "virtual_bus", cpu=True,
            ))  # fmt: skip
    for n in speeds:
        s = f"{n:g}"
        out.append(FigureDef(
            f"in_process_speedup/{s}", f"lockstep, both nodes in one process, {s} rpm", f"in_process/{s}",
            "speedup", "x", "rate", "cantools_codec",
        ))  # fmt: skip
    for n in speeds:
        s = f"{n:g}"
        out.append(FigureDef(
            f"plant_speedup_cpu/{s}", f"plant alone per CPU second, {s} rpm", f"plant/{s}", "speedup_cpu",
            "x", "rate", "cantools_codec", cpu=True,
        ))  # fmt: skip
        for part in ("gas_exchange", "combustion", "airpath", "bookkeeping"):
            out.append(FigureDef(
                f"plant_{part}_us/{s}", f"plant {part.replace('_', ' ')} per event, {s} rpm", f"plant/{s}",
                f"{part}_us_per_event", "us", "time_ms", "cantools_codec",
            ))  # fmt: skip
            out.append(FigureDef(
                f"plant_{part}_ms_per_s/{s}", f"plant {part.replace('_', ' ')} per simulated s, {s} rpm",
                f"plant/{s}", f"{part}_ms_per_sim_s", "ms", "time_ms", "cantools_codec",
            ))  # fmt: skip
    out.append(FigureDef(
        "campaign_runs_per_s", "campaign: 20 s runs per second per worker (in process)", "campaign",
        "runs_per_s", "runs/s", "rate", "cantools_codec",
    ))  # fmt: skip
    return out


def collect(defn: FigureDef, records: Sequence[dict[str, Any]], references: Sequence[dict[str, Any]]) -> dict:
    """One figure over the rounds: its summary, its ratio's summary and whether the median meets the goal.

    :param records: the measurement's record per round (``None`` where it did not run); a record with a
        ``reference`` of its own (:func:`bench.perf.reference.bracketed`) is divided by that one.
    :param references: the reference record per round (same order), for a record without its own.
    """
    values: list[float | None] = []
    ratios: list[float | None] = []
    for rec, ref in zip(records, references, strict=True):
        value = rec.get(defn.field) if rec else None
        if value is not None and defn.unit == "us":
            value_ms = value * 1e-3
        else:
            value_ms = value
        values.append(value)
        own = rec.get("reference") if rec else None
        ref_us = (own or ref)[defn.reference]["cpu_us"]
        ratios.append(cost_in_reference_ops(value_ms, defn.kind, ref_us))
    summary = summarise(values)
    return {
        "label": defn.label,
        "unit": defn.unit,
        "goal": defn.goal,
        "goal_op": defn.op if defn.goal is not None else None,
        "reference": defn.reference,
        "cpu": defn.cpu,
        **summary,
        "ratio": summarise(ratios),
        "met": meets(summary["median"], defn.goal, defn.op),
    }


def _num(v: float | None, unit: str) -> str:
    if v is None:
        return "—"
    if unit == "x":
        return f"{v:.1f}x"
    if unit == "runs/s":
        return f"{v:.2f}"
    return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


def _ratio(r: float | None) -> str:
    return "—" if r is None else (f"{r:.3g}" if r < 1000 else f"{r:.0f}")


def markdown(doc: dict[str, Any]) -> str:
    """The figures table: goal, median, min..max over the repeats, ratio to the reference, met."""
    load = doc["load"]
    refs = doc["reference"]
    lines = [
        f"`{doc['command']}` — {doc['options']['repeats']} repeats per figure, "
        f"{doc['machine']['cpus']} CPUs, load average (1 min) {load['min']:.2f}..{load['max']:.2f} "
        f"over the repeats ({doc['started']})",
        "",
        "Reference operations (median, min..max, wall us per operation): "
        + "; ".join(f"{name} {r['median']:.2f} ({r['min']:.2f}..{r['max']:.2f})" for name, r in refs.items()),
        "",
        "| figure | goal | median | min..max | ratio (reference ops) | met |",
        "|---|---|---|---|---|---|",
    ]
    for fig in doc["figures"].values():
        unit = fig["unit"]
        goal = "" if fig["goal"] is None else f"{fig['goal_op']} {_num(fig['goal'], unit)}"
        suffix = f" {unit}" if unit in ("ms", "us") else ""
        rng = "—" if fig["min"] is None else f"{_num(fig['min'], unit)}..{_num(fig['max'], unit)}"
        ratio = fig["ratio"]["median"]
        met = {True: "yes", False: "**no**", None: ""}[fig["met"]]
        against = fig["reference"]
        lines.append(
            f"| {fig['label']} | {goal} | {_num(fig['median'], unit)}{suffix} | {rng} | "
            f"{_ratio(ratio)} ({against}) | {met} |"
        )
    return "\n".join(lines) + "\n"
