"""``hil bench``: timing and throughput figures, each the median of repeats, with the machine's load.

Method (issue 19). The bench runs ``repeats`` (>= 5) *rounds*; a round measures once, in this order:

1. the reference operations (:mod:`bench.perf.reference`: python-can's virtual bus, cantools' codec);
2. per transport (the embedded hub; ``vcan0`` where this machine has it), per engine speed (1200, 1500,
   2100 rpm, a steady point each, :data:`bench.perf.runs.STEADY_POINT`): a *realtime* run with the
   controller (loop latency COMBUSTION -> SOI_CMD, both stamps on the engine side; lateness of cyclic and
   COMBUSTION frames against their scheduled instants), then a *lockstep* run (simulated s per wall s on
   the engine's clock, and the CPU of both nodes and the hub per simulated second);
3. per speed: lockstep with both nodes in this process (:mod:`bench.inprocess`), and the plant alone
   (``benchmarks/bench_plant.py``: speed per wall and per CPU second, and its cost per event and per
   simulated second split into air path, gas exchange, combustion and bookkeeping);
4. the controller's processing time per COMBUSTION frame, every law (``benchmarks/bench_controller.py``);
5. a campaign worker: back-to-back in-process runs of a 20 s scenario (runs per second).

Every measurement runs between two short repeats of the reference operations
(:func:`bench.perf.reference.bracketed`). Every figure is the median over the rounds with min and max,
every repeat is kept in the JSON with its load record (wall, CPU of this process and of the nodes,
1-minute load before and after), and each repeat's ratio to the reference operations measured around it
(:mod:`bench.perf.stats`). Nothing here asserts a goal: the table says which medians meet theirs. The
run's length on a quiet 2-CPU machine: about 12 minutes, ``--quick`` 3.5.

Optional, documented in the README: ``--affinity CPUS`` pins the bench and the nodes it starts (they
inherit it) to those CPUs; ``--rt-priority N`` runs the *realtime* runs' nodes under ``SCHED_FIFO``
priority N and the hub under N + 1 (it plays the wire, which no node's work may delay; needs root or
CAP_SYS_NICE; lockstep runs stay at normal priority, they never sleep); ``--busy-poll`` starts the
realtime runs' controllers with ``--busy-poll`` (:mod:`controller.pacing`).
"""

from __future__ import annotations

import dataclasses
import datetime
import os
import platform
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from transport import hub_config, vcan_available
from transport.hub import Hub

from . import reference, runs
from .figures import collect, definitions, markdown
from .stats import MIN_REPEATS, load_now, summarise

__all__ = ["BenchOptions", "MIN_REPEATS", "figures_of", "markdown", "options_for", "run_bench"]

SPEEDS_RPM = (1200.0, 1500.0, 2100.0)
CAMPAIGN_SCENARIO = runs.ROOT / "scenarios" / "case1.yaml"  #: 20 simulated seconds


@dataclass(frozen=True)
class BenchOptions:
    """What one ``hil bench`` measures and for how long (simulated seconds unless said otherwise)."""

    transports: tuple[str, ...] = ("hub",)
    speeds_rpm: tuple[float, ...] = SPEEDS_RPM
    repeats: int = MIN_REPEATS
    #: per realtime run (wall = simulated): 1,200 COMBUSTION frames at 1200 rpm, so a p99 is the 12th worst
    #: event, not the 4th of a 6 s run (whose p99 tails followed the host's noise between runs, issue 19)
    realtime_s: float = 20.0
    lockstep_s: float = 60.0  #: per lockstep run over the bus
    in_process_s: float = 60.0  #: per in-process lockstep run
    #: per plant repeat (3-10 s of wall, by speed): on this VM the plant's speed moved 240-358x between
    #: back-to-back 1 s runs (README, Timing), so a repeat must span more than one of its levels
    plant_s: float = 1200.0
    plant_split_s: float = 300.0  #: the plant's timed split pass (per-event costs over 10 s chunks)
    reference_s: float = 1.0  #: wall seconds per reference operation and round
    bracket_s: float = 0.25  #: wall seconds per reference operation before and after each measurement
    campaign_runs: int = 3  #: 20 s runs per campaign repeat
    controller_frames: int = 6000  #: COMBUSTION frames per law (``benchmarks/bench_controller.py``, >= 5000)
    quick: bool = False
    engine_file: str | None = None
    affinity: tuple[int, ...] | None = None
    rt_priority: int | None = None
    busy_poll: bool = False  #: realtime runs: the controller polls its bus (``--busy-poll``)


#: ``--quick``: the same rounds and figures, shorter repeats.
QUICK = {
    "realtime_s": 2.0, "lockstep_s": 10.0, "in_process_s": 10.0, "plant_s": 60.0, "plant_split_s": 20.0,
    "reference_s": 0.3, "bracket_s": 0.1, "campaign_runs": 1,
}  # fmt: skip


def options_for(*, quick: bool = False, **given: Any) -> BenchOptions:
    """Options of a full run, or of ``--quick``; ``given`` (not ``None``) overrides either.

    :raises ValueError: fewer than :data:`MIN_REPEATS` repeats (the text names the option).
    """
    values = {**(QUICK if quick else {}), **{k: v for k, v in given.items() if v is not None}}
    opts = dataclasses.replace(BenchOptions(), quick=quick, **values)
    if opts.repeats < MIN_REPEATS:
        raise ValueError(f"--repeats: expected at least {MIN_REPEATS}, but got {opts.repeats}")
    return opts


def machine() -> dict[str, Any]:
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "processor": platform.processor() or platform.machine(),
    }


@contextmanager
def fifo(priority: int | None, hub: Hub | None) -> Iterator[None]:
    """This thread (so the nodes it starts meanwhile) under SCHED_FIFO ``priority`` and the hub's thread
    one above (it plays the wire, which no node's work may delay; at most the policy's maximum), then
    both back as they were (a Linux scheduling policy is per thread), also when a change fails."""
    if priority is None:
        yield
        return
    hub_thread = getattr(hub, "_thread", None)
    tids = [0] + ([hub_thread.native_id] if hub_thread is not None and hub_thread.native_id else [])
    before = [(tid, os.sched_getscheduler(tid), os.sched_getparam(tid)) for tid in tids]
    top = os.sched_get_priority_max(os.SCHED_FIFO)
    try:
        for tid in tids:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(min(priority + (tid != 0), top)))
        yield
    finally:
        for tid, policy, param in before:
            try:
                os.sched_setscheduler(tid, policy, param)
            except OSError:  # the hub thread has ended
                pass


def apply_affinity(cpus: Sequence[int] | None) -> None:
    """Pin this process (and every process it starts) to ``cpus``."""
    if cpus is not None:
        os.sched_setaffinity(0, set(cpus))


def _say(progress: TextIO | None, text: str) -> None:
    if progress is not None:
        progress.write(f"hil bench: {text}\n")
        progress.flush()


def _record(figures: dict[str, Any], run: dict[str, Any]) -> dict[str, Any]:
    """A node run's repeat record: its figures, with the run's meter and the reference around it."""
    return {**figures, "meter": run["meter"], "reference": run["reference"]}


def _realtime_run(
    priority: int | None,
    scenario: Path,
    out: Path,
    bus: dict[str, Any],
    hub: Hub | None,
    engine_file: str | None,
    controller_args: tuple[str, ...],
) -> dict[str, Any]:
    """One realtime run (:func:`bench.perf.runs.bus_run`) with its nodes and the hub under ``priority``
    (:func:`fifo`); the reference operations around it stay at normal priority, as every other
    measurement's, and no two FIFO busy stretches meet between runs."""
    with fifo(priority, hub):
        return runs.bus_run(scenario, out, "realtime", bus, hub, engine_file, controller_args)


def _round(
    k: int,
    opts: BenchOptions,
    work: Path,
    transports: list[str],
    out: dict[str, list],
    say: Callable[[str], None],
) -> None:
    """One round: every measurement once, appended to ``out[measure]`` (see the module docstring)."""
    say(f"round {k + 1}/{opts.repeats}: reference operations")
    out["reference"].append(reference.measure(opts.reference_s))

    def bracketed(measurement: Callable[..., dict[str, Any]], *args: Any) -> dict[str, Any]:
        return reference.bracketed(opts.bracket_s, measurement, *args)

    for tr in transports:
        hub: Hub | None = None
        if tr == "vcan":
            bus: dict[str, Any] = {"interface": "socketcan", "channel": "vcan0"}
        else:
            hub = Hub(port=0).start()
            bus = hub_config(hub.port)
        try:
            for n in opts.speeds_rpm:
                say(f"round {k + 1}: {tr}: realtime {opts.realtime_s:g} s at {n:g} rpm")
                scen = runs.steady_scenario(work, n, opts.realtime_s)
                r = bracketed(
                    _realtime_run, opts.rt_priority, scen, work / f"{tr}-rt-{n:g}-{k}", bus, hub,
                    opts.engine_file, ("--busy-poll",) if opts.busy_poll else (),
                )  # fmt: skip
                rec = _record(runs.realtime_figures(r), r)
                if k == 0 and n == opts.speeds_rpm[0]:
                    out.setdefault("bus_load", []).append(runs.bus_load(r["emulator"]))
                out.setdefault(f"realtime/{tr}/{n:g}", []).append(rec)
            # start-up baseline: the CPU of a 1 s run is subtracted from the longer runs' (see runs.py)
            base_scen = runs.steady_scenario(work, opts.speeds_rpm[0], runs.BASELINE_S)
            base = runs.bus_run(base_scen, work / f"{tr}-base-{k}", "lockstep", bus, hub, opts.engine_file)
            base_cpu = (runs.bus_cpu_s(base["meter"]), base["emulator"]["sim_time_s"])
            for n in opts.speeds_rpm:
                say(f"round {k + 1}: {tr}: lockstep {opts.lockstep_s:g} s simulated at {n:g} rpm")
                scen = runs.steady_scenario(work, n, opts.lockstep_s)
                r = bracketed(
                    runs.bus_run, scen, work / f"{tr}-ls-{n:g}-{k}", "lockstep", bus, hub, opts.engine_file
                )
                cpu = runs.bus_cpu_s(r["meter"])
                fig = runs.lockstep_figures(r["emulator"], r["meter"], cpu_s=cpu, baseline=base_cpu)
                out.setdefault(f"lockstep/{tr}/{n:g}", []).append(_record(fig, r))
        finally:
            if hub is not None:
                hub.stop()
    for n in opts.speeds_rpm:
        say(f"round {k + 1}: in process: lockstep {opts.in_process_s:g} s simulated at {n:g} rpm")
        scen = runs.steady_scenario(work, n, opts.in_process_s)
        r = bracketed(runs.in_process_run, scen, work / f"inproc-{n:g}-{k}", opts.engine_file)
        fig = runs.lockstep_figures(r["emulator"], r["meter"], cpu_s=r["meter"]["cpu_s"], baseline=(0.0, 0.0))
        out.setdefault(f"in_process/{n:g}", []).append(_record(fig, r))
    for n in opts.speeds_rpm:
        say(f"round {k + 1}: plant alone: {opts.plant_s:g} s simulated at {n:g} rpm")
        out.setdefault(f"plant/{n:g}", []).append(
            bracketed(runs.plant_repeat, n, opts.plant_s, opts.plant_split_s)
        )
    say(f"round {k + 1}: controller processing per COMBUSTION frame, every law")
    out.setdefault("controller", []).append(bracketed(runs.controller_repeat, opts.controller_frames))
    say(f"round {k + 1}: campaign: {opts.campaign_runs} in-process run(s) of {CAMPAIGN_SCENARIO.name}")
    out.setdefault("campaign", []).append(bracketed(
        runs.campaign_repeat, CAMPAIGN_SCENARIO, work / f"campaign-{k}", opts.campaign_runs, opts.engine_file
    ))  # fmt: skip


def run_bench(
    opts: BenchOptions, *, progress: TextIO | None = None, command: str = "hil bench"
) -> dict[str, Any]:
    """Run every round (see the module docstring) and return the bench document (JSON-ready)."""
    apply_affinity(opts.affinity)
    transports = [tr for tr in opts.transports if tr != "vcan" or vcan_available()]
    doc: dict[str, Any] = {
        "command": command,
        "started": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "options": dataclasses.asdict(opts),
        "transports_skipped": [tr for tr in opts.transports if tr not in transports],
        "load_start": load_now(),
    }
    measures: dict[str, list] = {"reference": []}
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as tmp:
        for k in range(opts.repeats):
            _round(k, opts, Path(tmp), transports, measures, lambda text: _say(progress, text))
    doc["load_end"] = load_now()
    refs = measures.pop("reference")
    doc["reference"] = {name: summarise([r[name]["us"] for r in refs]) for name in reference.REFERENCES}
    doc["reference_repeats"] = refs
    loads = [
        m["meter"][key] for recs in measures.values() for m in recs if isinstance(m, dict) and "meter" in m
        for key in ("load1_before", "load1_after")
    ]  # fmt: skip
    doc["load"] = {"min": min(loads), "max": max(loads), "cpus": os.cpu_count()}
    doc["bus_load"] = measures.pop("bus_load", [None])[0]
    doc["measures"] = measures
    doc["figures"] = figures_of(doc)
    return doc


def figures_of(doc: dict[str, Any]) -> dict[str, Any]:
    """Every figure of a bench document, from its repeats (``measures``, ``reference_repeats``)."""
    opts, measures = doc["options"], doc["measures"]
    transports = [tr for tr in opts["transports"] if tr not in doc["transports_skipped"]]
    return {
        d.id: collect(d, measures[d.measure], doc["reference_repeats"])
        for d in definitions(transports, opts["speeds_rpm"]) if d.measure in measures
    }  # fmt: skip
