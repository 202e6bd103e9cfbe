"""Table 11 error response: exact with the true model, and each sensor error moves the prediction."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.calibration.sensitivity import TABLE11_ERRORS, error_response, main
from bench.calibration.table import read_sweep
from tests.calibration.test_fit import TRUE, _write_synthetic


@pytest.fixture(scope="module")
def rows(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    d = tmp_path_factory.mktemp("t11")
    _write_synthetic(d, n_points=20)
    return error_response(read_sweep(d), TRUE)


def test_without_sensor_error_the_true_model_predicts_ca50_exactly(rows: list[dict]) -> None:
    assert rows[0]["source"] == "No Error"
    assert rows[0]["ca50_err_max"] == pytest.approx(0.0, abs=1e-6)


def test_the_rows_follow_the_papers_table_11(rows: list[dict]) -> None:
    assert [(r["source"], r["error"]) for r in rows] == [(s, e) for s, e, _, _ in TABLE11_ERRORS]


@pytest.mark.parametrize("index", range(1, len(TABLE11_ERRORS)))
def test_every_sensor_error_moves_the_ca50_prediction(rows: list[dict], index: int) -> None:
    assert rows[index]["ca50_err_max"] > 1e-3


def test_opposite_errors_move_the_prediction_in_opposite_directions(rows: list[dict]) -> None:
    for plus, minus in zip(rows[1::2], rows[2::2], strict=True):
        assert plus["ca50_err_mean"] * minus["ca50_err_mean"] < 0


def test_a_missing_sweep_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "nothing"), "--out", str(tmp_path / "x.json")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
