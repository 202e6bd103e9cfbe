"""Realtime lateness of the engine node on vcan0 under cangen floods, for the README's reliability table.

Each case is a 6 s realtime run of Case 1 (``python -m emulator --mode realtime``) while cangen sends
random identifiers (11- and 29-bit), lengths and payloads on vcan0, ``nice -n 19``:

- flood ``none``, ``gap 0.5 ms``, ``gap 0.1 ms`` (cangen's ``-g``; the frame rate it reaches is measured
  from vcan0's own counter and printed: a fully loaded 500 kbit/s bus carries about 4,000 frames/s,
  1 Mbit/s about 8,000) and ``full`` (``-g 0``: as fast as cangen is scheduled);
- the engine under the default scheduler or under ``--rt-priority 50`` (SCHED_FIFO, as on a HIL bench).

Every figure is the median of ``--repeats`` runs (default 3) with min..max. Needs a vcan0 and root
(for SCHED_FIFO): ``.ci/vcan/with-vcan .venv/bin/python benchmarks/bench_flood.py [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
CHANNEL = "vcan0"
BUS_FRAMES = Path(f"/sys/class/net/{CHANNEL}/statistics/tx_packets")
RUN_S = 6.0
FLOODS: dict[str, list[str] | None] = {
    "none": None,
    "gap 0.5 ms": ["-g", "0.5"],
    "gap 0.1 ms": ["-g", "0.1"],
    "full": ["-g", "0", "-p", "1"],
}
SCHEDULING = {"default": [], "SCHED_FIFO 50": ["--rt-priority", "50"]}


def one_run(flood: list[str] | None, sched: list[str], work: Path) -> dict[str, float]:
    """One realtime run; lateness p50/p99/max (ms, cyclic and COMBUSTION frames) and the bus frame rate."""
    summary = work / "engine.json"
    cmd = [sys.executable, "-m", "emulator", "--scenario", str(REPO / "scenarios" / "case1.yaml"),
           "--mode", "realtime", "--duration", f"{RUN_S:g}", "--summary", str(summary),
           "--interface", "socketcan", "--channel", CHANNEL, *sched]  # fmt: skip
    cangen = None
    if flood is not None:
        cangen = ["nice", "-n", "19", "cangen", CHANNEL, "-e", "-I", "r", "-L", "r", "-D", "r", *flood]
    before = int(BUS_FRAMES.read_text())
    proc = subprocess.Popen(cangen, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) if cangen else None
    try:
        run = subprocess.run(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if run.returncode != 0:
            raise SystemExit(
                f"bench_flood: the emulator failed (exit {run.returncode}): {run.stderr.strip()[-300:]}"
            )
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(10)
    carried = int(BUS_FRAMES.read_text()) - before
    result = json.loads(summary.read_text())
    own = sum(result["frames_sent"].values())
    out = {"bus_fps": (carried - own) / result["wall_time_s"]}
    for kind in ("cyclic", "combustion"):
        for stat in ("p50", "p99", "max"):
            out[f"{kind}_{stat}_ms"] = result["lateness_ms"][kind][stat]
    return out


def summarise(runs: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Per figure: median, min and max over the repeats."""
    return {
        key: {
            "median": statistics.median(r[key] for r in runs),
            "min": min(r[key] for r in runs),
            "max": max(r[key] for r in runs),
        }  # fmt: skip
        for key in runs[0]
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per case (default 3)")
    parser.add_argument("--json", metavar="FILE", help="write every run and figure as JSON")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: expected >= 1, but got {args.repeats}")
    if not BUS_FRAMES.exists():
        parser.error(f"no {CHANNEL} here: run under .ci/vcan/with-vcan")
    if os.geteuid() != 0:
        parser.error("SCHED_FIFO needs root (run under .ci/vcan/with-vcan, whose guest runs as root)")
    doc: dict[str, Any] = {"run_s": RUN_S, "repeats": args.repeats, "cases": []}
    print("| engine | flood | flood frames/s | cyclic p50 / p99 / max, ms | COMBUSTION p50 / p99 / max |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for sched_name, sched in SCHEDULING.items():
            for flood_name, flood in FLOODS.items():
                runs = [one_run(flood, sched, Path(tmp)) for _ in range(args.repeats)]
                fig = summarise(runs)
                doc["cases"].append(
                    {"scheduling": sched_name, "flood": flood_name, "runs": runs, "figures": fig}
                )

                def cell(kind: str, fig: dict = fig) -> str:
                    return " / ".join(f"{fig[f'{kind}_{s}_ms']['median']:.2f}" for s in ("p50", "p99", "max"))

                rate = fig["bus_fps"]
                spread = f"{rate['median']:,.0f} ({rate['min']:,.0f}..{rate['max']:,.0f})"
                row = f"| {sched_name} | {flood_name} | {spread} | {cell('cyclic')} | {cell('combustion')} |"
                print(row, flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
