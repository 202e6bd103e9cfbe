"""bench.calibration.table: one typed row schema for sweep.csv, written and read by the same code."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from bench.calibration import table as T
from bench.calibration.table import COLUMNS, REQUIRED_COLUMNS, SweepRow, SweepTableError
from controller import model as M


def _row(point: int = 0, cylinder: int = 1, **changes: float) -> SweepRow:
    values = {name: (k + 1) / 4 for k, name in enumerate(COLUMNS)}  # exact in 9 digits
    values.update(point=point, cylinder=cylinder, n_events=50, x_o2_im=0.2, x_o2_em=0.1)
    values.update(changes)
    return SweepRow(**values)


def test_the_header_is_the_row_schema_in_order() -> None:
    assert COLUMNS == tuple(f.name for f in dataclasses.fields(SweepRow))
    assert COLUMNS[:2] == ("point", "cylinder") and len(COLUMNS) == 29
    assert set(REQUIRED_COLUMNS) <= set(COLUMNS)


def test_every_column_is_documented_with_its_unit() -> None:
    doc = T.__doc__ or ""
    for col in COLUMNS:
        assert f"\n{col} " in doc, f"column {col} not documented"


def test_rows_read_back_as_written_to_nine_significant_digits(tmp_path: Path) -> None:
    rows = [_row(p, c, ca50_cad=8.123456789123, soc_cad=math.nan) for p in range(2) for c in M.CYLINDERS]
    back = T.read_table(T.write_table(tmp_path / "sweep.csv", rows))
    assert len(back) == 12
    assert (back[7].point, back[7].cylinder, back[7].n_events) == (1, 2, 50)
    assert back[0].ca50_cad == 8.12345679 and math.isnan(back[0].soc_cad)
    assert dataclasses.replace(back[3], ca50_cad=rows[3].ca50_cad, soc_cad=0.0) == dataclasses.replace(
        rows[3], soc_cad=0.0
    )


def test_file_format_integers_then_nine_digit_floats(tmp_path: Path) -> None:
    text = T.write_table(tmp_path / "sweep.csv", [_row(3, 4, speed_rpm=1234.56789012)]).read_text()
    header, line = text.splitlines()
    assert header == ",".join(COLUMNS)
    cells = dict(zip(COLUMNS, line.split(","), strict=True))
    assert (cells["point"], cells["cylinder"], cells["n_events"], cells["speed_rpm"]) == (
        "3",
        "4",
        "50",
        "1234.56789",
    )


def test_a_table_with_only_the_required_columns_reads_with_nan_elsewhere(tmp_path: Path) -> None:
    path = tmp_path / "sweep.csv"
    path.write_text(",".join(REQUIRED_COLUMNS) + "\n" + ",".join(["0", "1"] + ["1.5"] * 11) + "\n")
    (row,) = T.read_table(path)
    assert row.ca50_cad == 1.5 and math.isnan(row.ca50_drift_cad) and row.n_events == 0


@pytest.mark.parametrize(("point", "needle"), [("nan", "point"), ("1.5", "point")])
def test_a_point_index_must_be_an_integer(tmp_path: Path, point: str, needle: str) -> None:
    path = tmp_path / "sweep.csv"
    path.write_text(",".join(REQUIRED_COLUMNS) + "\n" + ",".join([point, "1"] + ["1.5"] * 11) + "\n")
    with pytest.raises(SweepTableError, match=f"line 2: column {needle}: expected an integer"):
        T.read_table(path)


def test_egr_is_eq1_of_the_measured_o2_fractions() -> None:
    assert T.egr_eq1(0.2, 0.1) == M.egr_from_o2(M.X_O2_AMB, 0.2, 0.1)


@pytest.mark.parametrize(("x_im", "x_em"), [(0.2, M.X_O2_AMB), (math.nan, 0.1), (-0.1, 0.1)])
def test_egr_is_nan_where_eq1_refuses_the_fractions(x_im: float, x_em: float) -> None:
    assert math.isnan(T.egr_eq1(x_im, x_em))


def test_the_fit_view_converts_units_and_drops_unusable_rows(tmp_path: Path) -> None:
    rows = [_row(p, c, p_im_kpa=200.0) for p in range(13) for c in M.CYLINDERS]
    rows[0] = dataclasses.replace(rows[0], t_ivc_K_true=math.nan)
    T.write_table(tmp_path / "sweep.csv", rows)
    table = T.read_sweep(tmp_path)
    assert len(table) == 77
    assert table.p_im_bar[0] == 2.0
    assert table.egr[0] == T.egr_eq1(0.2, 0.1)


def test_drift_above_the_limits_marks_a_row_unsettled() -> None:
    rows = [_row(ca50_drift_cad=0.05, p_im_drift_kpa=0.5), _row(ca50_drift_cad=0.2, p_im_drift_kpa=0.5)]
    assert list(T.SweepTable.from_rows(rows).unsettled) == [False, True]


def test_too_few_usable_rows_for_a_cylinder_is_an_error(tmp_path: Path) -> None:
    T.write_table(tmp_path / "sweep.csv", [_row(p, c) for p in range(11) for c in M.CYLINDERS])
    with pytest.raises(SweepTableError, match="cylinder 1: 11 usable rows, need at least 12"):
        T.read_sweep(tmp_path)
