"""``hil paper``: the paper's four cases with every law the controller has, in one table.

The laws are the controller's own (:class:`controller.modes.LawName`, in its order), so a law added
there is run and reported here without a change; the paper reports the adaptive and feedforward laws
on every case and PID on Case 1 (:mod:`bench.paper_figures`), the other rows have no paper figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TextIO

from common.progress import Progress
from controller.modes import LawName

from .report import write_paper
from .run import run_scenario

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"

#: The paper's four cases (Tables 7-10), in its order.
PAPER_SCENARIOS: tuple[str, ...] = ("case1.yaml", "case2.yaml", "case3.yaml", "case4.yaml")
#: Every law of the controller, in its order.
PAPER_LAWS: tuple[str, ...] = tuple(law.value for law in LawName)
#: (scenario file, law) of every paper run: every case with every law.
PAPER_RUNS: tuple[tuple[str, str], ...] = tuple((s, law) for s in PAPER_SCENARIOS for law in PAPER_LAWS)


def run_paper(
    out_dir: str | Path,
    *,
    mode: str = "lockstep",
    bus: dict[str, Any] | None = None,
    scenario_dir: str | Path | None = None,
    model_file: str | None = None,
    engine_file: str | None = None,
    progress: TextIO | None = None,
    in_process: bool = False,
) -> list[dict[str, Any]]:
    """Run every paper case with every law; write ``paper.json`` and ``paper.md`` into ``out_dir``.

    :param engine_file: a shipped engine's name or an engine file for every case (default: each
        scenario's own engine, else the default engine).
    :param in_process: both nodes in this process (lockstep only, see :mod:`bench.inprocess`).
    """
    out = Path(out_dir)
    scenarios = Path(scenario_dir) if scenario_dir is not None else SCENARIO_DIR
    docs = []
    bar = None if progress is None else Progress("hil paper", len(PAPER_RUNS), unit="runs", stream=progress)
    tty = bar is not None and bar.enabled  # a terminal: one progress line, not every run's own lines
    for index, (scenario, law) in enumerate(PAPER_RUNS, 1):
        if tty:
            bar.update(index - 1, f"{scenario} {law}")  # type: ignore[union-attr]
        elif progress is not None:
            progress.write(f"hil paper: [{index}/{len(PAPER_RUNS)}] {scenario} {law}\n")
        result = run_scenario(
            scenarios / scenario,
            law,
            out / f"{Path(scenario).stem}-{law}",
            mode=mode,
            bus=bus,
            model_file=model_file,
            engine_file=engine_file,
            progress=None if tty else progress,
            in_process=in_process,
        )
        docs.append(result.metrics)
    if tty:
        bar.update(len(PAPER_RUNS))  # type: ignore[union-attr]
    write_paper(docs, out)
    return docs
