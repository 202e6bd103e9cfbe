"""bench.calibration.sweep: design, one tiny end-to-end sweep through the node, resume, determinism."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from bench.buslog import read_log, relative_time
from bench.calibration import design as D
from bench.calibration import sweep as S
from bench.calibration import table as T
from bench.calibration.table import SweepRow

TINY = dict(duration_s=1.0, window_s=0.5, workers=1)


def test_design_within_table2_ranges_and_deterministic() -> None:
    pts = D.design(288, seed=0)
    assert len(pts) == 288
    assert pts == D.design(288, seed=0)
    assert pts != D.design(288, seed=1)
    for key, lo, hi, _ in D.RANGES:
        v = np.array([p[key] for p in pts])
        assert v.min() >= lo and v.max() <= hi, key
        # Latin hypercube: one point in each of the 288 strata of every dimension.
        strata = np.floor((v - lo) / (hi - lo) * 288 - 1e-6).astype(int)
        assert np.unique(np.clip(strata, 0, 287)).size >= 286, key


def test_design_is_space_filling() -> None:
    u = D.maximin_lhs(64, 6, seed=0)
    rng = np.random.default_rng(123)

    def min_dist(x: np.ndarray) -> float:
        d = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        return float(d.min())

    random_dists = [min_dist(rng.random((64, 6))) for _ in range(20)]
    assert min_dist(u) > max(random_dists)
    assert np.all(np.abs(np.sort(u, axis=0) - (np.arange(64)[:, None] + 0.5) / 64) <= 0.5 / 64 + 1e-12)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep")
    S.run_sweep(2, out, seed=0, keep_logs=True, **TINY)
    return out


def test_tiny_sweep_end_to_end(tiny: Path) -> None:
    with (tiny / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == T.COLUMNS
    assert [(int(r["point"]), int(r["cylinder"])) for r in rows] == [
        (p, c) for p in range(2) for c in range(1, 7)
    ]
    for r in rows:
        assert int(r["n_events"]) >= 1
        assert abs(float(r["soi_cad"]) - float(r["set_soi_cad"])) <= 0.011  # the override, on the frame grid
        assert abs(float(r["speed_rpm"]) - float(r["set_speed_rpm"])) < 1.0
        for col in ("p_im_kpa", "t_im_K", "ca50_cad", "soc_cad", "t_ivc_K_true", "p_ivc_bar_true"):
            assert np.isfinite(float(r[col])), col
        assert float(r["soc_cad"]) < float(r["ca50_cad"])
    assert sorted(p.name for p in (tiny / "logs").iterdir()) == ["point_000.blf", "point_001.blf"]
    assert sorted(p.name for p in (tiny / "points").iterdir()) == ["000.json", "001.json"]


def test_a_kept_point_log_read_back_gives_the_same_rows(tiny: Path) -> None:
    table = [r for r in T.read_table(tiny / "sweep.csv") if r.point == 1]
    start = TINY["duration_s"] - TINY["window_s"]
    from_log = S.rows_from_frames(relative_time(read_log(tiny / "logs" / "point_001.blf")), start)
    for row in table:
        for name, value in from_log[row.cylinder].items():
            assert value == pytest.approx(getattr(row, name), rel=1e-8, nan_ok=True), (row.cylinder, name)


def test_same_seed_same_csv_bytes(tiny: Path, tmp_path: Path) -> None:
    S.run_sweep(2, tmp_path, seed=0, **TINY)
    assert (tmp_path / "sweep.csv").read_bytes() == (tiny / "sweep.csv").read_bytes()


def test_resume_skips_finished_points(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    S.run_sweep(2, tmp_path, seed=0, **TINY)
    first = (tmp_path / "sweep.csv").read_bytes()
    (tmp_path / "points" / "001.json").unlink()
    ran: list[int] = []
    real = S.run_point

    def counting(index: int, *args: object, **kwargs: object) -> list[SweepRow]:
        ran.append(index)
        return real(index, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(S, "run_point", counting)
    S.run_sweep(2, tmp_path, seed=0, resume=True, **TINY)
    assert ran == [1]
    assert (tmp_path / "sweep.csv").read_bytes() == first
    ran.clear()
    S.run_sweep(2, tmp_path, seed=0, resume=True, **TINY)
    assert ran == []


def test_resume_refuses_other_parameters(tmp_path: Path) -> None:
    S.run_sweep(1, tmp_path, seed=0, **TINY)
    with pytest.raises(S.SweepError, match="resume"):
        S.run_sweep(2, tmp_path, seed=0, resume=True, **TINY)


@pytest.mark.parametrize(
    "argv", [["--points", "0"], ["--seed", "-1"], ["--workers", "0"], ["--duration", "0.01"]]
)
def test_bad_arguments_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    assert S.main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "error" in err and argv[0].lstrip("-") in err


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"points": 0}, "points: expected 1..10000, got 0"),
        ({"points": True}, "points: expected an integer in 1..10000, got True"),
        ({"seed": -1}, "seed: expected 0..2147483647, got -1"),
        ({"workers": 257}, "workers: expected 1..256, got 257"),
        ({"duration_s": float("nan")}, "duration_s: expected a number in 0.2..600 s, got nan"),
        ({"duration_s": 2.0, "window_s": 2.0}, "window_s: expected > 0 and < 2 s, got 2.0"),
    ],
)
def test_bad_sweep_parameters_are_common_config_messages(tmp_path: Path, kwargs: dict, message: str) -> None:
    with pytest.raises(S.SweepError) as info:
        S.run_sweep(**{"out_dir": tmp_path / "o", **kwargs})
    assert str(info.value) == message
    assert not (tmp_path / "o").exists()


def test_unparsable_argument_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        S.main(["--points", "x", "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert capsys.readouterr().err.strip().count("\n") == 0


def test_out_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "f"
    f.write_text("x")
    assert S.main(["--points", "1", "--out", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_out_that_cannot_be_created_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "f"
    f.write_text("x")
    out = f / "sweep"  # below a regular file: mkdir fails with NotADirectoryError
    assert S.main(["--points", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {out}: cannot create the output directory: Not a directory"
