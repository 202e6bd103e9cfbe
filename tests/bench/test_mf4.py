"""`hil run --log run.mf4`: an MF4 bus log scores exactly as the BLF one of the same run (lockstep, one
seed, in process). Needs asammdf (the extra mf4): run by `make test-mf4`, skipped elsewhere."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from bench.cli import main

ROOT = Path(__file__).resolve().parents[2]
if os.environ.get("HIL_REQUIRE_MF4") != "1":  # make test-mf4: asammdf must be there, no skip
    pytest.importorskip("asammdf")


def test_an_mf4_run_log_scores_exactly_as_the_blf_log_of_the_same_run(tmp_path: Path) -> None:
    scores = {}
    for log in ("bus.blf", "run.mf4"):
        out = tmp_path / Path(log).suffix[1:]
        argv = ["run", str(ROOT / "scenarios" / "case2.yaml"), "--in-process", "--duration", "4"]
        assert main([*argv, "--out", str(out), "--log", log]) == 0
        assert (out / log).stat().st_size > 0
        scores[log] = json.loads((out / "metrics.json").read_text())
    assert scores["run.mf4"]["rows"] == scores["bus.blf"]["rows"]
    assert main(["score", str(tmp_path / "mf4" / "run.mf4"), "--out", str(tmp_path / "again")]) == 0
    assert json.loads((tmp_path / "again" / "metrics.json").read_text())["rows"] == scores["bus.blf"]["rows"]
