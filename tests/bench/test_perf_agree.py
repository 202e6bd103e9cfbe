"""Two bench runs' agreement (issue 19): relative difference of medians and the table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.perf.agree import agreement, machine_speed, main, relative_difference


def _figure(label: str, median: float, ratio: float | None = None) -> dict:
    fig = {"label": label, "unit": "ms", "median": median, "min": median, "max": median}
    return fig if ratio is None else {**fig, "ratio": {"median": ratio}}


def _doc(**medians: float) -> dict:
    return {"figures": {k: _figure(k, v) for k, v in medians.items()}}


def test_relative_difference_is_symmetric_and_taken_over_the_smaller() -> None:
    assert relative_difference(1.0, 1.2) == pytest.approx(0.2)
    assert relative_difference(1.2, 1.0) == pytest.approx(0.2)
    assert relative_difference(0.0, 0.0) == 0.0
    assert relative_difference(0.0, 1.0) == float("inf")


def test_a_figure_25_percent_apart_does_not_agree_within_20_percent() -> None:
    rows = agreement(_doc(lat=1.0, speed=30.0), _doc(lat=1.25, speed=33.0), 0.2)
    assert {r["id"]: r["agree"] for r in rows} == {"lat": False, "speed": True}


def test_figures_only_one_run_has_are_left_out() -> None:
    assert [r["id"] for r in agreement(_doc(a=1.0, b=2.0), _doc(a=1.0))] == ["a"]


def test_cli_exit_codes(tmp_path: Path, capsys) -> None:
    a, b, bad = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "bad.json"
    a.write_text(json.dumps(_doc(x=1.0)))
    b.write_text(json.dumps(_doc(x=1.1)))
    bad.write_text("[]")
    assert main([str(a), str(b)]) == 0
    assert "1 of 1 medians within 20%" in capsys.readouterr().out
    assert main([str(a), str(b), "--tolerance", "0.05"]) == 1
    assert main([str(a), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.json: not a hil bench document" in err[0]


def test_ratios_are_compared_beside_the_medians_but_do_not_decide_the_exit(tmp_path: Path, capsys) -> None:
    # run B on a machine 1.5x slower at that moment: its figure and its reference op both moved
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"figures": {"lat": _figure("lat", 1.0, ratio=100.0)}}))
    b.write_text(json.dumps({"figures": {"lat": _figure("lat", 1.5, ratio=105.0)}}))
    rows = agreement(json.loads(a.read_text()), json.loads(b.read_text()))
    assert (rows[0]["agree"], rows[0]["ratio_agree"]) == (False, True)
    assert main([str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "0 of 1 medians within 20%" in out and "1 of 1 ratios within 20%" in out


def test_machine_speed_is_the_range_of_every_reference_repeat_of_the_run() -> None:
    around = {"virtual_bus": {"cpu_us": 9.0, "before": 6.5, "after": 11.5}}
    doc = {
        "reference_repeats": [{"virtual_bus": {"cpu_us": 7.0}}, {"virtual_bus": {"cpu_us": 7.5}}],
        "measures": {"plant/1200": [{"reference": around}, None, {"speedup": 1.0}]},
    }
    assert machine_speed(doc) == {"virtual_bus": (6.5, 11.5)}
