"""``hil studies`` (also ``hil paper --studies``): the paper's Tables 11 and 12 on this engine.

- Table 12: every law of the controller (:data:`bench.paper.PAPER_LAWS`) on Case 2's first
  operating point (10 s), without and with 0.5 CAD CA50 measurement noise; per cylinder the whole-run
  standard deviation of CA50 - reference, start-up transient included, as in the paper (which
  reports the adaptive law only), and score v2's steady-state std over the last 2 s and cycles to
  enter and stay within +-1 and +-0.1 CAD (:mod:`bench.metrics`).
- Table 11: the calibrated model's CA50 prediction error with one sensor error at a time, over a
  calibration sweep (``--sweep DIR``; a fresh 288-point sweep is run when none is given). It is
  computed by :func:`bench.calibration.sensitivity.error_response` with the controller's default model
  (``table11.json``, as ``python -m bench.calibration.sensitivity`` writes it).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO

import yaml

from .paper import PAPER_LAWS
from .paper_figures import TABLE11, TABLE12_ERR_STD, TABLE12_NOISE_CAD
from .report import _num, settle_cell
from .run import run_scenario
from .score import load_run, whole_run_err_std

CASE2_FIRST_POINT = {
    "t": 0, "speed_rpm": 1200, "charge_temp_K": 300, "boost_bar": 2.0, "phi": 0.7, "egr": 0.25, "ca50_ref": 8,
}  # fmt: skip


def _noise_scenario(directory: Path, noise_cad: float) -> Path:
    path = directory / f"case2-op1-noise{noise_cad:g}.yaml"
    doc = {
        "name": f"case2-op1-noise-{noise_cad:g}",
        "duration_s": 10,
        "seed": 0,
        "noise": {"ca50_meas_std": noise_cad},
        "setpoints": [CASE2_FIRST_POINT],
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def _phase0_rows(metrics: dict[str, Any]) -> dict[int, dict[str, Any]]:
    return {int(r["cylinder"]): r for r in metrics["rows"] if int(r["phase"]) == 0}


def table12(
    out: Path,
    *,
    bus: dict[str, Any] | None,
    progress: TextIO | None,
    in_process: bool = True,
    engine_file: str | None = None,
    laws: tuple[str, ...] = PAPER_LAWS,
) -> list[dict[str, Any]]:
    """Table 12's rows per law and cylinder, both noise levels: the whole-run std of CA50 - reference
    (CAD), the steady-state std over the last 2 s (CAD) and the cycles to stay within ±1 and ±0.1 CAD,
    with the paper's figures on the adaptive law's rows (``None`` on the others)."""
    rows = []
    for law in laws:
        stds, scored = {}, {}
        for noise in (0.0, TABLE12_NOISE_CAD):
            run = run_scenario(
                _noise_scenario(out, noise), law, out / f"table12-{law}-noise{noise:g}",
                bus=bus, progress=progress, in_process=in_process, engine_file=engine_file,
            )  # fmt: skip
            stds[noise] = whole_run_err_std(load_run(run.log))
            scored[noise] = _phase0_rows(run.metrics)
        for c in range(1, 7):
            quiet, noisy = scored[0.0].get(c, {}), scored[TABLE12_NOISE_CAD].get(c, {})
            paper = TABLE12_ERR_STD[c] if law == "adaptive" else (None, None)
            rows.append({
                "law": law,
                "cylinder": c,
                "ours_no_noise": stds[0.0][str(c)],
                "ours_noise": stds[TABLE12_NOISE_CAD][str(c)],
                "ss_std_no_noise": quiet.get("err_std"),
                "ss_std_noise": noisy.get("err_std"),
                "settle_cycles_noise": noisy.get("settle_cycles"),
                "settle_cycles_0p1_noise": noisy.get("settle_cycles_0p1"),
                "paper_no_noise": paper[0],
                "paper_noise": paper[1],
            })  # fmt: skip
    return rows


def table11(
    out: Path, sweep_dir: Path | None, progress: TextIO | None, engine_file: str | None = None
) -> list[dict[str, Any]]:
    """Table 11's rows (CAD), ours next to the paper's (a fresh sweep on ``engine_file`` when no
    ``sweep_dir`` is given)."""
    if sweep_dir is None:
        from .calibration.sweep import run_sweep

        sweep_dir = run_sweep(288, out / "sweep", seed=0, engine=engine_file).parent
    from controller.model import load_model

    from .calibration.fit import read_sweep
    from .calibration.sensitivity import error_response

    model = load_model(None)
    ours = error_response(read_sweep(sweep_dir), model)
    (out / "table11.json").write_text(
        json.dumps({"model": model.source, "rows": ours}, indent=2) + "\n", encoding="utf-8"
    )
    return [
        {**row, "paper_std": paper[2], "paper_max": paper[3]}
        for row, paper in zip(ours, TABLE11, strict=True)
    ]


def run_studies(
    out_dir: str | Path,
    *,
    sweep_dir: str | Path | None = None,
    bus: dict[str, Any] | None = None,
    progress: TextIO | None = None,
    in_process: bool = True,
    engine_file: str | None = None,
) -> dict[str, Any]:
    """Run both studies; writes ``studies.json`` and ``studies.md`` into ``out_dir``.

    :param in_process: Table 12's runs with both nodes in this process (default), else as processes
        on ``bus``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "table11": table11(out, Path(sweep_dir) if sweep_dir else None, progress, engine_file),
        "table12": table12(out, bus=bus, progress=progress, in_process=in_process, engine_file=engine_file),
    }
    (out / "studies.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    (out / "studies.md").write_text(studies_markdown(doc), encoding="utf-8")
    return doc


def studies_markdown(doc: dict[str, Any]) -> str:
    lines = [
        "## Table 11: CA50 prediction error with one sensor error (CAD)",
        "",
        "| Error source | Error | Ours: mean | Ours: std | Ours: max | Paper: std | Paper: max |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in doc["table11"]:
        lines.append(
            f"| {r['source']} | {r['error']} | {r['ca50_err_mean']:+.2f} | {r['ca50_err_std']:.2f} | "
            f"{r['ca50_err_max']:.2f} | {r['paper_std']:.2f} | {r['paper_max']:.2f} |"
        )
    lines += [
        "",
        f"## Table 12: every law, Case 2 first operating point, without / with {TABLE12_NOISE_CAD:g} CAD "
        "CA50 noise",
        "",
        "Whole-run std of CA50 - ref over all controlled cycles, start-up included (the paper's Table 12, "
        "adaptive law only); SS std = std over the last 2 s; settle = cycles to enter and stay within "
        "±1 / ±0.1 CAD with noise (never = not by the end). CAD unless cycles.",
        "",
        "| Law | Cylinder | Ours: no noise | Ours: noise | Paper: no noise | Paper: noise | SS std: no noise "
        "| SS std: noise | Settle ±1 / ±0.1 CAD: noise |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["table12"]:
        lines.append(
            f"| {r.get('law', 'adaptive')} | {r['cylinder']} | {_num(r['ours_no_noise'], 4)} | "
            f"{_num(r['ours_noise'], 4)} | {_num(r['paper_no_noise'], 4)} | {_num(r['paper_noise'], 4)} | "
            f"{_num(r.get('ss_std_no_noise'), 4)} | {_num(r.get('ss_std_noise'), 4)} | "
            f"{settle_cell(r, 'settle_cycles_noise')} / {settle_cell(r, 'settle_cycles_0p1_noise')} |"
        )
    return "\n".join(lines) + "\n"
