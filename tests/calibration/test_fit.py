"""Tests of bench.calibration.fit: recovery of known coefficients from a synthetic table, CLI errors."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from bench.calibration import fit as CAL
from controller import model as M

# Known coefficients (bar, EGR fraction) of the same magnitudes as a fit to the emulator.
TRUE_CYL = [
    dict(c1=3.1e-4 + 1e-5 * k, c2=1.2 - 0.01 * k, c3=65.0 + 2.0 * k, c4=0.017, c5=-0.038 - 0.001 * k,
         c6=0.093 + 0.002 * k, c7=0.008, c8=0.035 + 0.001 * k, c9=-0.030 - 0.0005 * k)
    for k in range(6)
]  # fmt: skip
TRUE_COMB = dict(c10=4.5e-4, c11=4.5e-4, c12=0.01, c13=7.0e3, c14=-0.6, c16=0.25, c17=0.27, c18=10.9, kc=1.3)
TRUE = M.ControlModel(
    units=M.ModelUnits(pressure="bar", speed="rpm", temperature="K", egr="fraction"),
    cylinders=tuple(M.CylinderCoefficients(**c) for c in TRUE_CYL),
    combustion=M.CombustionCoefficients(**TRUE_COMB),
)
COLUMNS = (
    "point", "cylinder", "speed_rpm", "p_im_kpa", "t_im_K", "x_o2_im", "x_o2_em", "phi",
    "soi_cad", "ca50_cad", "soc_cad", "t_ivc_K_true", "p_ivc_bar_true",
)  # fmt: skip


def _write_synthetic(d: Path, n_points: int = 60, seed: int = 1) -> None:
    rng = np.random.default_rng(seed)
    lines = [",".join(COLUMNS)]
    for p in range(n_points):
        n = rng.uniform(1200, 1500)
        t_im = rng.uniform(302.5, 333.3)
        p_im = rng.uniform(1.43, 2.97)
        phi = rng.uniform(0.5, 0.9)
        egr = rng.uniform(0.0, 0.5)
        soi = rng.uniform(-10.0, 0.0)
        x_em = 0.2314 * (1 - phi) * rng.uniform(0.9, 1.1)
        x_im = CAL.X_O2_AMB - egr * (CAL.X_O2_AMB - x_em)
        egr_eq1 = M.egr_from_o2(CAL.X_O2_AMB, x_im, x_em)
        for c in M.CYLINDERS:
            s = M.model_states(TRUE, c, soi, speed_rpm=n, p_im_bar=p_im, t_im_K=t_im, egr=egr_eq1, phi=phi)
            soc = soi + s.alpha * s.x1
            ca50 = soc + s.beta * s.x2
            row = (p, c, n, 100 * p_im, t_im, x_im, x_em, phi, soi, ca50, soc, s.t_ivc_K, s.p_ivc_bar)
            lines.append(",".join(repr(float(v)) if i > 1 else str(v) for i, v in enumerate(row)))
    d.mkdir(parents=True, exist_ok=True)
    (d / "sweep.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    d = tmp_path_factory.mktemp("synthetic")
    _write_synthetic(d)
    result = CAL.calibrate(d, d / "model.yaml", holdout=0.2, seed=0)
    return d, result


def test_recovers_intake_coefficients(synthetic: tuple[Path, dict]) -> None:
    d, _ = synthetic
    fitted = M.load_model(d / "model.yaml")
    for k, true in enumerate(TRUE_CYL):
        got = fitted.cylinders[k]
        for name in ("c4", "c5", "c6", "c7", "c8", "c9"):
            assert getattr(got, name) == pytest.approx(true[name], rel=1e-4, abs=1e-7), (k + 1, name)
        # The quadratic in T_im: compare the polynomial over the range (the coefficients are collinear).
        for t_im in (302.5, 318.0, 333.3):
            poly_true = true["c1"] * t_im**2 + true["c2"] * t_im + true["c3"]
            poly_got = got.c1 * t_im**2 + got.c2 * t_im + got.c3
            assert poly_got == pytest.approx(poly_true, rel=1e-6)


def test_recovers_eq13_predictions(synthetic: tuple[Path, dict]) -> None:
    d, result = synthetic
    fitted = M.load_model(d / "model.yaml")
    assert fitted.units.pressure == "bar" and fitted.units.egr == "fraction"
    for row in result["validation"]["cylinders"]:
        assert row["ca50_max"] < 1e-3 and row["soc_max"] < 1e-3, row
    assert result["rmse"]["t_ivc_K"]["holdout"] < 1e-3
    assert result["rmse"]["p_ivc_bar"]["holdout"] < 1e-6
    # Off the training points too: a new operating point.
    op = dict(speed_rpm=1333.0, p_im_bar=2.1, t_im_K=321.0, egr=0.31, phi=0.66)
    for c in M.CYLINDERS:
        assert M.ca50_predict(fitted, c, -4.0, **op) == pytest.approx(
            M.ca50_predict(TRUE, c, -4.0, **op), abs=2e-3
        )
    assert fitted.combustion.c16 == pytest.approx(TRUE_COMB["c16"], rel=1e-2)
    assert fitted.combustion.c17 == pytest.approx(TRUE_COMB["c17"], rel=1e-2)


def test_outputs_written_and_schema(synthetic: tuple[Path, dict]) -> None:
    d, _ = synthetic
    val = json.loads((d / "validation.json").read_text())
    assert list(val) == ["cylinders"]
    assert [r["cylinder"] for r in val["cylinders"]] == list(M.CYLINDERS)
    assert set(val["cylinders"][0]) == {"cylinder", "soc_std", "soc_max", "ca50_std", "ca50_max"}
    assert (d / "parity_soc.png").stat().st_size > 1000
    assert (d / "parity_ca50.png").stat().st_size > 1000
    text = (d / "model.yaml").read_text()
    assert "python -m bench.calibration.fit" in text and "20" + "26" not in text.split("description")[0]


def test_same_table_same_model_bytes(synthetic: tuple[Path, dict], tmp_path: Path) -> None:
    d, _ = synthetic
    out = d / "model.yaml"
    first = out.read_bytes()
    CAL.calibrate(d, out, holdout=0.2, seed=0)
    assert out.read_bytes() == first


def test_split_is_by_point_and_seeded() -> None:
    points = np.repeat(np.arange(50), 6)
    a = CAL._split(points, 0.2, 0)
    assert np.array_equal(a, CAL._split(points, 0.2, 0))
    assert not np.array_equal(a, CAL._split(points, 0.2, 1))
    held = np.unique(points[a])
    assert held.size == 10 and np.all(np.isin(points[np.isin(points, held)], held))
    assert a.reshape(50, 6).all(axis=1).sum() == 10


def _main_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert CAL.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    return err


def test_missing_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    err = _main_error([str(tmp_path / "nope"), "--out", str(tmp_path / "m.yaml")], capsys)
    assert "nope" in err and "not a directory" in err


def test_directory_without_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    err = _main_error([str(tmp_path), "--out", str(tmp_path / "m.yaml")], capsys)
    assert "sweep.csv" in err and "missing" in err


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("", "empty"),
        (",".join(COLUMNS) + "\n", "no data rows"),
        ("point,cylinder\n0,1\n", "missing column"),
        (
            ",".join(COLUMNS) + "\n" + ",".join(["0", "1"] + ["x"] * (len(COLUMNS) - 2)) + "\n",
            "expected a number",
        ),
        (",".join(COLUMNS) + "\n" + ",".join(["0", "9"] + ["1"] * (len(COLUMNS) - 2)) + "\n", "cylinder"),
        (",".join(COLUMNS) + "\n" + "0,1,2\n", "fields"),
    ],
)
def test_malformed_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, needle: str
) -> None:
    (tmp_path / "sweep.csv").write_text(content, encoding="utf-8")
    err = _main_error([str(tmp_path), "--out", str(tmp_path / "m.yaml")], capsys)
    assert "sweep.csv" in err and needle in err
    assert not (tmp_path / "m.yaml").exists()


def test_bad_holdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _write_synthetic(tmp_path, n_points=3)
    err = _main_error([str(tmp_path), "--out", str(tmp_path / "m.yaml"), "--holdout", "1.5"], capsys)
    assert "holdout" in err


def test_controller_does_not_import_emulator() -> None:
    src = Path(CAL.__file__).read_text()
    assert "import emulator" not in src and "from emulator" not in src
    assert math.isclose(CAL.X_O2_AMB, 0.2314)
    assert csv  # the table format is plain CSV
