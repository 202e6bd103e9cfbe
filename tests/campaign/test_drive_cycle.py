"""Drive cycles: setpoints from a CSV, interpolated linearly; bad files are one-line scenario errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from emulator.scenario import ScenarioError, load_scenario

from .conftest import REPO

HEAD = (
    "name: c\nduration_s: 20\nsetpoints:\n  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 2.0, "
    "phi: 0.7, egr: 0.25, ca50_ref: 8}\ndrive_cycle: cycle.csv\n"
)


def _scenario(tmp_path: Path, csv: str) -> Path:
    (tmp_path / "cycle.csv").write_text(csv, encoding="utf-8")
    path = tmp_path / "s.yaml"
    path.write_text(HEAD, encoding="utf-8")
    return path


def test_a_drive_cycle_sets_its_columns_interpolated_linearly_between_rows(tmp_path):
    s = load_scenario(_scenario(tmp_path, "# synthetic\nt,speed_rpm,ca50_ref\n0,1200,8\n10,1500,10\n"))
    assert s.targets_at(5.0)["speed_rpm"] == pytest.approx(1350.0)
    assert s.targets_at(2.5)["ca50_ref"] == pytest.approx(8.5)


def test_keys_a_drive_cycle_does_not_carry_follow_the_setpoints(tmp_path):
    s = load_scenario(_scenario(tmp_path, "t,speed_rpm\n0,1200\n10,1500\n"))
    assert s.targets_at(5.0)["boost_bar"] == 2.0 and s.targets_at(5.0)["charge_temp_K"] == 300.0


def test_a_drive_cycle_holds_its_last_row_after_its_end(tmp_path):
    s = load_scenario(_scenario(tmp_path, "t,phi\n0,0.6\n4,0.9\n"))
    assert s.targets_at(15.0)["phi"] == pytest.approx(0.9)


@pytest.mark.parametrize(
    ("csv", "expected"),
    [
        ("t,speed_rpm\n0,1200\n", "at least 2 rows"),
        ("time,speed_rpm\n0,1200\n1,1300\n", "first column t"),
        ("t,rpm\n0,1200\n1,1300\n", "column 'rpm': unknown"),
        ("t,speed_rpm\n0,1200\n0,1300\n", "line 3: t: expected a time after 0 s"),
        ("t,speed_rpm\n1,1200\n2,1300\n", "line 2: t: expected 0 for the first row"),
        ("t,speed_rpm\n0,1200\n1,3000\n", "line 3: speed_rpm: expected 800..2100 rpm"),
        ("t,speed_rpm\n0,1200\n1,fast\n", "line 3: speed_rpm: expected a number"),
        ("t,speed_rpm\n0,1200\n1\n", "line 3: expected 2 values"),
    ],
)
def test_a_bad_drive_cycle_is_one_scenario_error_line_naming_file_line_and_column(tmp_path, csv, expected):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_scenario(tmp_path, csv))
    text = str(err.value)
    assert "drive_cycle" in text and "cycle.csv" in text and expected in text and "\n" not in text


def test_a_missing_drive_cycle_file_is_a_scenario_error(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(HEAD, encoding="utf-8")
    with pytest.raises(ScenarioError, match="drive_cycle: .*cycle.csv: cannot read"):
        load_scenario(path)


def test_the_shipped_cycle_is_ten_minutes_marked_synthetic_and_inside_the_paper_envelope():
    csv = REPO / "scenarios" / "cycles" / "synthetic-transient-10min.csv"
    assert "SYNTHETIC" in csv.read_text(encoding="utf-8").splitlines()[0]
    s = load_scenario(REPO / "scenarios" / "cycle-synthetic.yaml")
    assert s.duration_s == 600 and s.drive_cycle is not None and s.drive_cycle.end_s == 600
    speeds = s.drive_cycle.columns["speed_rpm"]
    assert 1200 <= min(speeds) and max(speeds) <= 1500 and max(speeds) - min(speeds) > 200


def test_the_shipped_cycle_is_what_its_generator_writes():
    import subprocess
    import sys

    text = subprocess.run(
        [sys.executable, str(REPO / "tools" / "make_drive_cycle.py"), "--out", "/dev/stdout"],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO)},
    ).stdout
    assert text == (REPO / "scenarios" / "cycles" / "synthetic-transient-10min.csv").read_text(
        encoding="utf-8"
    )
