"""What a new user meets first: `hil run` defaults to the adaptive law, `hil run --log NAME` picks the
log's format, `hil score LOG` writes beside the log into a folder named after it, the run's JSON has
the log's wall-clock start."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from bench.cli import build_parser, main, score_dir

ROOT = Path(__file__).resolve().parents[2]
CASE2 = str(ROOT / "scenarios" / "case2.yaml")


def test_hil_run_defaults_to_the_adaptive_law() -> None:
    assert build_parser().parse_args(["run", CASE2, "--out", "o"]).law == "adaptive"


def test_hil_score_writes_beside_the_log_into_a_folder_named_after_it() -> None:
    assert score_dir(Path("out/c2/bus.asc")) == Path("out/c2/bus")
    assert score_dir(Path("logs/run.2026.blf")) == Path("logs/run.2026")


def test_a_run_scored_again_by_hil_score_leaves_the_run_directory_as_it_was(tmp_path: Path, capsys) -> None:
    out = tmp_path / "c2"
    before = time.time()
    assert main(["run", CASE2, "--in-process", "--duration", "3", "--out", str(out), "--log", "bus.asc"]) == 0
    files = sorted(p.name for p in out.iterdir())
    run = json.loads((out / "run.json").read_text())
    assert run["law"] == "adaptive"
    assert before - 1.0 <= run["log"]["start_unix_s"] <= time.time() and run["log"]["clock"] == "sim"
    assert main(["score", str(out / "bus.asc")]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*files, "bus"])
    assert (out / "bus" / "metrics.json").is_file() and (out / "bus" / "ca50.png").is_file()
    assert f"metrics: {out / 'bus' / 'metrics.json'}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("log", "message"),
    [("sub/run.blf", "--log: expected a file name in --out DIR (e.g. run.mf4), but got sub/run.blf"),
     ("run.xyz", "--log: expected a file ending in one of ")],
)  # fmt: skip
def test_a_bad_run_log_name_is_a_one_line_usage_error(tmp_path: Path, capsys, log: str, message: str) -> None:
    assert main(["run", CASE2, "--in-process", "--out", str(tmp_path / "o"), "--log", log]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {message}")
    assert not (tmp_path / "o").exists()
