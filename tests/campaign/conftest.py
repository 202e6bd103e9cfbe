"""A small campaign file for the campaign tests: Case 2 for 1.5 s, two laws, two pressure biases (4 runs)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def write_campaign(directory: Path, body: str) -> Path:
    path = directory / "campaign.yaml"
    path.write_text(body.replace("CASES", str(REPO / "scenarios")), encoding="utf-8")
    return path


@pytest.fixture
def small_campaign(tmp_path: Path) -> Path:
    return write_campaign(
        tmp_path,
        "name: small\nduration_s: 1.5\nmatrix:\n  scenarios: [CASES/case2.yaml]\n  laws: [adaptive, pid]\n"
        "  bias: {pim_bar: [0.0, 0.1]}\n",
    )


def without_wall_time(rows: list[dict]) -> list[dict]:
    """The rows without the wall-clock column (the only field that may differ between two runs)."""
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


def need_dask() -> None:
    """Skip without Dask distributed (the optional extra ``cluster``), except under CI, where it is installed
    (``make test`` installs ``.[dev,cluster]``) and its absence is a failure."""
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        import distributed  # noqa: F401
    else:
        pytest.importorskip("distributed")
