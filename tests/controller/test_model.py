"""Tests of controller.model against hand arithmetic with the paper.yaml coefficients (Tables 3-5)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from controller import model as M
from controller import model_file

PAPER = M.MODELS_DIR / "paper.yaml"
# Cylinder 1 (Table 3/4) and the shared Table 5 coefficients, typed in independently of the file.
C1 = dict(c1=-7.35e-4, c2=0.842, c3=-12.1, c4=0.111, c5=-0.167, c6=0.0204, c7=0.0600, c8=-0.0580, c9=0.0810)
C6 = dict(c1=-8.73e-4, c2=0.839, c3=4.69, c4=0.112, c5=-0.166, c6=0.0136, c7=0.0594, c8=-0.0388, c9=0.0582)
T5 = dict(
    c10=1.11e-5, c11=8.03e-4, c12=7.56e-2, c13=8.22e4, c14=-1.15, c16=4.59, c17=0.628, c18=0.0251, kc=1.25
)
OP = dict(speed_rpm=1200.0, p_im_bar=2.0, t_im_K=300.0, egr=0.25, phi=0.7)


def _v_m3(theta_cad: float) -> float:
    b, s, rod = 0.126, 0.166, 0.251
    a = s / 2
    vd = math.pi * b * b / 4 * s
    vc = vd / 16
    th = math.radians(theta_cad)
    return vc + math.pi * b * b / 4 * (
        rod + a - a * math.cos(th) - math.sqrt(rod**2 - (a * math.sin(th)) ** 2)
    )


@pytest.fixture(scope="module")
def paper() -> M.ControlModel:
    return M.load_model(PAPER)


# ------------------------------------------------------------------------------------------ geometry


@pytest.mark.parametrize(
    ("theta_cad", "expected_L"),
    [(0.0, 0.1294), (180.0, 0.1294 + 2.0699), (-180.0, 0.1294 + 2.0699), (-148.5, 2.094)],
)
def test_cylinder_volume_L(theta_cad: float, expected_L: float) -> None:
    assert M.cylinder_volume_m3(theta_cad) * 1e3 == pytest.approx(expected_L, abs=5e-4)


def test_geometry_displaced_and_clearance_volume_L() -> None:
    g = M.PAPER_GEOMETRY
    assert g.displaced_volume_m3 * 1e3 == pytest.approx(2.0699, abs=1e-4)
    assert g.clearance_volume_m3 * 1e3 == pytest.approx(0.1294, abs=1e-4)
    assert M.cylinder_volume_m3(-148.5) / g.clearance_volume_m3 == pytest.approx(16.18, abs=0.01)


# ------------------------------------------------------------------------------------------ Eq. (1)


@pytest.mark.parametrize(
    ("amb", "intake", "exh", "egr_fraction"),
    [
        (0.21, 0.21, 0.05, 0.0),
        (0.21, 0.13, 0.05, 0.5),
        (0.2095, 0.17, 0.08, (0.2095 - 0.17) / (0.2095 - 0.08)),
    ],
)
def test_egr_from_o2_fraction(amb: float, intake: float, exh: float, egr_fraction: float) -> None:
    assert M.egr_from_o2(amb, intake, exh) == pytest.approx(egr_fraction, rel=1e-12)


@pytest.mark.parametrize(
    ("amb", "intake", "exh", "match"),
    [
        (0.21, 0.15, 0.21, "denominator"),
        (21.0, 15.0, 5.0, "x_o2_amb"),
        (0.21, -0.1, 0.05, "x_o2_int"),
        (0.21, 0.15, math.nan, "x_o2_exh"),
    ],
)
def test_egr_from_o2_rejects(amb: float, intake: float, exh: float, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        M.egr_from_o2(amb, intake, exh)


# ------------------------------------------------------------------------------------------ Eqs. (3), (4)


@pytest.mark.parametrize(("cyl", "c"), [(1, C1), (6, C6)])
def test_t_ivc_K_by_hand_bar_rpm_percent(paper: M.ControlModel, cyl: int, c: dict) -> None:
    # Eq. (3) with P in bar, N in rpm, EGR in percent (25 %).
    poly = c["c1"] * 300.0**2 + c["c2"] * 300.0 + c["c3"]
    expected = poly * 0.7 ** c["c4"] * 1200.0 ** c["c5"] * 2.0 ** c["c7"] / (1 + 25.0) ** c["c6"]
    got = M.t_ivc_K(paper, cyl, t_im_K=300.0, p_im_bar=2.0, speed_rpm=1200.0, phi=0.7, egr=0.25)
    assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(("cyl", "c"), [(1, C1), (6, C6)])
def test_p_ivc_bar_by_hand(paper: M.ControlModel, cyl: int, c: dict) -> None:
    expected = 300.0 ** c["c8"] * 1200.0 ** c["c9"] * 2.0  # Eq. (4)
    assert M.p_ivc_bar(paper, cyl, t_im_K=300.0, p_im_bar=2.0, speed_rpm=1200.0) == pytest.approx(expected)


def test_polytropic_soi_bar_K_by_hand() -> None:
    ratio = _v_m3(-148.5) / _v_m3(-6.0)
    assert M.p_soi_bar(2.5, -6.0, 1.25) == pytest.approx(2.5 * ratio**1.25, rel=1e-12)
    assert M.t_soi_K(350.0, -6.0, 1.25) == pytest.approx(350.0 * ratio**0.25, rel=1e-12)


def test_alpha_beta_by_hand(paper: M.ControlModel) -> None:
    assert M.alpha(1200.0, 0.7, paper) == pytest.approx(1200.0 * 0.7 ** (-0.0756))  # Eq. (17)
    assert M.beta(0.7, paper) == pytest.approx(0.7**0.628)  # Eq. (18)


def _hand_eq35(c: dict, soi_prev_cad: float, ca50_ref_cad: float = 8.0, x_r: float = 0.0642) -> float:
    """Eq. (35) step by step, P bar, N rpm, T K, EGR percent in Eqs. (3)/(15), X_d as a fraction."""
    tim, pim, n, phi, egr_frac = 300.0, 2.0, 1200.0, 0.7, 0.25
    egr_pct = 100.0 * egr_frac
    t_ivc = (c["c1"] * tim**2 + c["c2"] * tim + c["c3"]) * phi ** c["c4"] * n ** c["c5"] * pim ** c["c7"]
    t_ivc /= (1 + egr_pct) ** c["c6"]
    p_ivc = tim ** c["c8"] * n ** c["c9"] * pim
    r = _v_m3(-148.5) / _v_m3(soi_prev_cad)
    p_soi = p_ivc * r ** T5["kc"]
    t_soi = t_ivc * r ** (T5["kc"] - 1)
    delay = (
        (T5["c10"] * egr_pct + T5["c11"])
        * n
        * phi ** (-T5["c12"])
        * math.exp(T5["c13"] * p_soi ** T5["c14"] / t_soi)
    )
    burn = T5["c18"] * (1 + egr_frac + x_r) ** T5["c16"] * phi ** T5["c17"]
    return ca50_ref_cad - delay - burn


@pytest.mark.parametrize(("cyl", "c"), [(1, C1), (6, C6)])
@pytest.mark.parametrize("soi_prev_cad", [-10.0, -6.0, 0.0])
def test_soi_feedforward_cad_by_hand(paper: M.ControlModel, cyl: int, c: dict, soi_prev_cad: float) -> None:
    got = M.soi_feedforward(paper, cyl, 8.0, soi_prev_cad, **OP)
    assert got == pytest.approx(_hand_eq35(c, soi_prev_cad), rel=1e-10)


@pytest.mark.parametrize("soi_cad", [-10.0, -4.0, 0.0])
def test_ca50_predict_cad_is_eq13_inverse_of_eq35(paper: M.ControlModel, soi_cad: float) -> None:
    # Eq. (13): CA50 = SOI + delay + burn; Eq. (35) with V_SOI at the same SOI: SOI = ref - delay - burn.
    delay_plus_burn = 8.0 - _hand_eq35(C1, soi_cad)
    assert M.ca50_predict(paper, 1, soi_cad, **OP) == pytest.approx(soi_cad + delay_plus_burn, rel=1e-10)


def test_x2_uses_fraction_dilution(paper: M.ControlModel) -> None:
    assert M.x2(paper, egr=0.25, x_r=0.0642) == pytest.approx(0.0251 * (1 + 0.25 + 0.0642) ** 4.59)


# ------------------------------------------------------------------------------------------ model file


def test_paper_yaml_is_tables_3_to_5(paper: M.ControlModel) -> None:
    assert paper.units == M.ModelUnits(pressure="bar", speed="rpm", temperature="K", egr="percent")
    assert paper.cylinder(1) == M.CylinderCoefficients(**C1)
    assert paper.cylinder(6) == M.CylinderCoefficients(**C6)
    assert paper.combustion == M.CombustionCoefficients(**T5)
    assert [paper.cylinder(n).c3 for n in M.CYLINDERS] == [-12.1, -10.2, -11.2, -5.21, -4.29, 4.69]


def _write(tmp_path: Path, data: dict, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _paper_dict() -> dict:
    return yaml.safe_load(PAPER.read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    ("pressure", "per_bar"),
    [("bar", 1.0), ("kPa", 100.0), ("Pa", 1e5)],
)
def test_units_pressure_conversion_kpa_pa(tmp_path: Path, pressure: str, per_bar: float) -> None:
    # Re-express the coefficients for another pressure unit; every output must be unchanged.
    d = _paper_dict()
    d["units"]["pressure"] = pressure
    for cyl in d["cylinders"].values():
        k = per_bar ** (-cyl["c7"])  # P_bar^c7 = P_u^c7 per_bar^-c7
        cyl["c1"], cyl["c2"], cyl["c3"] = cyl["c1"] * k, cyl["c2"] * k, cyl["c3"] * k
    d["combustion"]["c13"] *= per_bar ** (-d["combustion"]["c14"])
    conv = M.load_model(_write(tmp_path, d))
    ref = M.load_model(PAPER)
    for cyl in (1, 4):
        assert M.t_ivc_K(
            conv, cyl, t_im_K=310, p_im_bar=2.2, speed_rpm=1300, phi=0.6, egr=0.2
        ) == pytest.approx(
            M.t_ivc_K(ref, cyl, t_im_K=310, p_im_bar=2.2, speed_rpm=1300, phi=0.6, egr=0.2), rel=1e-12
        )
        assert M.p_ivc_bar(conv, cyl, t_im_K=310, p_im_bar=2.2, speed_rpm=1300) == pytest.approx(
            M.p_ivc_bar(ref, cyl, t_im_K=310, p_im_bar=2.2, speed_rpm=1300), rel=1e-12
        )
        assert M.soi_feedforward(conv, cyl, 8.0, -6.0, **OP) == pytest.approx(
            M.soi_feedforward(ref, cyl, 8.0, -6.0, **OP), rel=1e-10
        )


def test_units_egr_fraction_by_hand(tmp_path: Path) -> None:
    d = _paper_dict()
    d["units"]["egr"] = "fraction"
    m = M.load_model(_write(tmp_path, d))
    c = C1
    poly = c["c1"] * 300.0**2 + c["c2"] * 300.0 + c["c3"]
    expected = poly * 0.7 ** c["c4"] * 1200.0 ** c["c5"] * 2.0 ** c["c7"] / (1 + 0.25) ** c["c6"]
    assert M.t_ivc_K(m, 1, t_im_K=300.0, p_im_bar=2.0, speed_rpm=1200.0, phi=0.7, egr=0.25) == pytest.approx(
        expected
    )
    assert M.x1(m, egr=0.25, p_soi=60.0, t_soi=900.0) == pytest.approx(
        (1.11e-5 * 0.25 + 8.03e-4) * math.exp(8.22e4 * 60.0**-1.15 / 900.0)
    )
    pct = M.load_model(PAPER)
    assert M.x1(pct, egr=0.25, p_soi=60.0, t_soi=900.0) == pytest.approx(
        (1.11e-5 * 25.0 + 8.03e-4) * math.exp(8.22e4 * 60.0**-1.15 / 900.0)
    )


def _mut(path: list, value: object = None, delete: bool = False):
    def f(d: dict) -> dict:
        node = d
        for k in path[:-1]:
            node = node[k]
        if delete:
            del node[path[-1]]
        else:
            node[path[-1]] = value
        return d

    return f


@pytest.mark.parametrize(
    ("mutate", "key"),
    [
        (_mut(["bogus"], 1), "bogus"),
        (_mut(["units"], delete=True), "units"),
        (_mut(["units", "pressure"], "psi"), "units"),
        (_mut(["units", "speed"], delete=True), "units.speed"),
        (_mut(["cylinders", 6], delete=True), "cylinders.6"),
        (_mut(["cylinders", 7], dict(C1)), "cylinders.7"),
        (_mut(["cylinders", 3, "c10"], 1.0), "cylinders.3.c10"),
        (_mut(["cylinders", 2, "c5"], delete=True), "cylinders.2.c5"),
        (_mut(["cylinders", 2, "c5"], float("nan")), "cylinders.2.c5"),
        (_mut(["combustion", "c13"], float("inf")), "combustion.c13"),
        (_mut(["combustion", "kc"], "1e-5"), "combustion.kc"),
        (_mut(["combustion", "c15"], 1.0), "combustion.c15"),
        (_mut(["description"], 3), "description"),
    ],
)
def test_bad_model_file_names_file_and_key(tmp_path: Path, mutate, key: str) -> None:
    p = _write(tmp_path, mutate(_paper_dict()), "bad.yaml")
    with pytest.raises(M.ModelFileError) as exc:
        M.load_model(p)
    assert str(p) in str(exc.value)
    assert f": {key}" in str(exc.value)


@pytest.mark.parametrize("text", ["[1, 2]", "units: {pressure: bar", ""])
def test_bad_model_file_not_a_mapping_or_yaml(tmp_path: Path, text: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(M.ModelFileError, match="bad.yaml"):
        M.load_model(p)


def test_missing_model_file(tmp_path: Path) -> None:
    with pytest.raises(M.ModelFileError, match="nope.yaml"):
        M.load_model(tmp_path / "nope.yaml")


def test_load_model_none_prefers_default_yaml(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = _paper_dict()
    (tmp_path / "paper.yaml").write_text(yaml.safe_dump(d), encoding="utf-8")
    monkeypatch.setattr(model_file, "MODELS_DIR", tmp_path)
    assert M.load_model(None).source == str(tmp_path / "paper.yaml")
    d["description"] = "calibrated"
    (tmp_path / "default.yaml").write_text(yaml.safe_dump(d), encoding="utf-8")
    m = M.load_model(None)
    assert (m.source, m.description) == (str(tmp_path / "default.yaml"), "calibrated")


def test_cylinder_number_out_of_range(paper: M.ControlModel) -> None:
    with pytest.raises(ValueError, match="cylinder"):
        paper.cylinder(0)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (_mut(["combustion", "kc"], 0.9),
         "combustion.kc: expected a polytropic exponent, a number > 1 and <= 1.7, got 0.9"),
        (_mut(["units", "pressure"], "psi"), "units.pressure: expected one of bar, kPa, Pa, got 'psi'"),
        (_mut(["units", "egr"], 25), "units.egr: expected a string, got 25"),
        (_mut(["cylinders", 7], dict(C1)), "cylinders.7: unknown cylinder; allowed: 1, 2, 3, 4, 5, 6"),
        (_mut(["cylinders", 4], delete=True), "cylinders.4: missing (required cylinders: 1, 2, 3, 4, 5, 6)"),
        (_mut(["combustion", "c12"], "7.56e-2x"),
         "combustion.c12: expected a finite number (YAML 1.1 floats need a dot, e.g. 1.0e-5), "
         "got '7.56e-2x'"),
        (_mut(["bogus"], 1), "bogus: unknown key; allowed: combustion, cylinders, description, units"),
    ],
)  # fmt: skip
def test_model_file_rules_are_common_config_rules_with_one_line_messages(
    tmp_path: Path, mutate, message: str
) -> None:
    p = _write(tmp_path, mutate(_paper_dict()), "bad.yaml")
    with pytest.raises(M.ModelFileError) as exc:
        M.load_model(p)
    assert str(exc.value) == f"{p}: {message}"


def test_units_built_in_code_are_checked_as_in_a_file() -> None:
    with pytest.raises(ValueError, match="pressure: expected one of bar, kPa, Pa, got 'psi'"):
        M.ModelUnits(pressure="psi", speed="rpm", temperature="K", egr="percent")
