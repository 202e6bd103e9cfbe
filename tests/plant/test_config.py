"""The plant's engine-file loader (emulator/plant/config.py on common.config): one-line errors naming
``section.key`` and the allowed range; every range and cross-field rule of the plant is enforced."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest
import yaml

import engines
from emulator.plant.config import PlantConfigError, load_engine_config, parse_engine_config

SOURCE = "x.yaml"


def _shipped() -> dict[str, Any]:
    _, data = engines.read_engine_data(None)
    data.pop("ecu", None)
    return data


def _set(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``section.key`` or ``section.key[i]`` in the parsed engine file."""
    section, key = path.split(".")
    match = re.fullmatch(r"(\w+)\[(\d+)\]", key)
    if match:
        data[section][match[1]][int(match[2])] = value
    else:
        data[section][key] = value


def _error(path: str, value: Any) -> str:
    data = _shipped()
    _set(data, path, value)
    with pytest.raises(PlantConfigError) as info:
        parse_engine_config(data, SOURCE)
    text = str(info.value)
    assert "\n" not in text
    return text


def test_the_shipped_engine_loads() -> None:
    cfg = parse_engine_config(_shipped(), SOURCE)
    assert cfg.name == "maxxforce13" and cfg.geometry.n_cyl == 6
    assert cfg == load_engine_config()


@pytest.mark.parametrize(
    "path,value,allowed",
    [
        ("geometry.bore_m", -0.1, "> 0 and <= 0.5 m"),
        ("airpath.substep_s", 0.01, "> 0 and <= 0.005 s"),
        ("charge_temp.coolant_K", 500.0, "230..420 K"),
        ("intake_mixing.near_amp", 1.0, "0..0.9"),
        ("sensors.maf_tau_s", 0.0, "> 0 and <= 1 s"),
        ("airpath_control.u_egr_max_pct", 120.0, "> 0 and <= 100 %"),
        ("valves.intake_count", 0, "1..4"),
        ("gas_exchange.r_gas", 8.314, "200..400 J/(kg K)"),
        ("walls.initial_K", 1000.0, "230..800 K"),
        ("injection.rail_min_bar", 250.0, "> 300 and <= 4000 bar"),
        ("combustion.comb_eff", 1.2, "> 0 and <= 1"),
        ("cylinders.soi_offset_cad[2]", 9.0, "-5..5 CAD"),
    ],
)
def test_an_out_of_range_value_is_one_line_naming_the_key_and_the_range(
    path: str, value: Any, allowed: str
) -> None:
    assert _error(path, value) == f"{SOURCE}: {path}: expected {allowed}, got {value!r}"


_POSITIVE = """
geometry: bore_m stroke_m
airpath: p_amb T_amb V_im V_em V_d J_t A_egrmax A_vgtmax R_c R_t tau_egr1 tau_egr2 tau_vgt egr_area_scale
airpath: vgt_area_scale w_t_init_rad_s substep_s
airpath_control: boost_sched_pr u_egr_max_pct
charge_temp: cac_core_J_per_K cac_coolant_W_per_K egr_core_J_per_K egr_coolant_W_per_K manifold_tau_s
charge_temp: coolant_K coolant_tau_s
intake_mixing: mixer_volume_m3 rail_volume_m3 near_ref_flow_m3_s jet_J_opt jet_J_width air_duct_diameter_m
intake_mixing: egr_inlet_diameter_m
sensors: map_tau_s map_ecu_filter_s maf_tau_s tim_tau_ref_s tim_ref_flow_kg_s tim_tau_min_s tim_tau_max_s
sensors: o2_im_t63_s o2_em_t63_s
valves: intake_diameter_m intake_max_lift_m exhaust_diameter_m exhaust_max_lift_m lift_shape_exp
gas_exchange: r_gas coarse_cad overlap_cad event_cad branch_volume_m3 blowdown_width_cad stale_cycles
walls: coolant_K resistance_K_per_W capacity_J_per_K initial_K
injection: rail_ref_fuel_mg hole_diameter_m nozzle_cd fuel_density_kg_m3
combustion: grid_cad burn_grid_cad c_mod_per_ms c_diss_per_ms premix_dur_cad o2_ref p_ref_pa lhv_J_per_kg
combustion: comb_eff premix_prep_frac
"""  # each must be > 0
_NON_NEGATIVE = """
airpath: tau_degr tau_dvgt u_vgt_min_pct
airpath_control: ff_filter_s vgt_ff_lag_s boost_lag_s boost_kp boost_ki_per_s startup_boost_kp
airpath_control: startup_boost_ki_per_s boost_int_limit_bar egr_kp egr_ki_per_s egr_int_limit
charge_temp: cac_gas_eff egr_gas_eff trim_kp trim_gain_per_s trim_limit_K
intake_mixing: runner_volume_m3 near_amp near_flow_exp near_amp_max jet_amp
sensors: tim_flow_exp o2_im_transport_m3 o2_em_transport_m3
"""  # each must be >= 0


def _paths(table: str) -> list[str]:
    rows = [line.split(":") for line in table.strip().splitlines()]
    return [f"{section}.{key}" for section, keys in rows for key in keys.split()]


_OTHER = [  # (path, bad value, key the message names when not the path itself)
    ("geometry.compression_ratio", 1.0, None),
    ("geometry.conrod_m", 0.08, None),  # <= stroke / 2
    ("geometry.ivo_cad", -720.0, None),
    ("geometry.ivc_cad", -370.0, None),  # before IVO
    ("geometry.ivc_cad", 0.0, None),
    ("geometry.evo_cad", 0.0, None),
    ("geometry.evo_cad", 360.0, None),  # >= ivo + 720
    ("geometry.evc_cad", 130.0, None),  # before EVO
    ("geometry.evc_cad", 580.0, None),  # >= ivc + 720
    ("airpath.substep_s", 0.0051, None),
    ("airpath.tau_degr", 1.01, None),
    ("airpath.tau_dvgt", 1.01, None),
    ("airpath.Pi_egropt", 0.0, None),
    ("airpath.Pi_egropt", 1.0, None),
    ("airpath.u_vgt_min_pct", 100.0, None),
    ("airpath.c_egr[0]", 0.0, None),  # f_egr a downward parabola
    ("airpath_control.pem_limit_ratio", 1.0, None),
    ("airpath_control.u_egr_max_pct", 100.1, None),
    ("charge_temp.cac_gas_eff", 1.01, None),
    ("charge_temp.egr_gas_eff", 1.01, None),
    ("intake_mixing.jet_pattern[0]", 1.5, None),
    ("intake_mixing.jet_pattern", [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], None),  # mean not zero
    ("intake_mixing.near_amp_max", 0.85, "intake_mixing.jet_amp"),  # near_amp_max + jet_amp >= 0.9
    ("sensors.tim_tau_min_s", 6.0, None),  # > tim_tau_max_s
    ("valves.intake_count", 0, None),
    ("valves.exhaust_count", 0, None),
    ("valves.cd_ld", [0.1], None),
    ("valves.cd_ld", [0.0, 0.05, 0.10, 0.15, 0.20, 0.30, 0.25, 0.40], None),  # not ascending
    ("valves.cd_intake", [0.7, 0.6], None),
    ("valves.cd_exhaust", [0.7, 0.6], None),
    ("valves.cd_intake[3]", 0.0, None),
    ("valves.cd_exhaust[3]", 1.01, None),
    ("gas_exchange.gamma", 1.0, None),
    ("gas_exchange.gamma", 1.67, None),
    ("gas_exchange.coarse_cad", 21.0, None),
    ("gas_exchange.overlap_cad", 13.0, None),  # > coarse_cad
    ("gas_exchange.event_cad", 13.0, None),  # > coarse_cad
    ("gas_exchange.exhaust_branch[5]", 3, None),
    ("injection.rail_min_bar", 300.0, None),
    ("injection.rail_min_bar", 1900.0, None),  # > rail_pressure_bar
    ("injection.rail_pressure_bar", 2600.0, None),  # > rail_max_bar
    ("injection.n_holes", 0, None),
    ("injection.nozzle_cd", 1.01, None),
    ("combustion.woschni_z_max", 0.99, None),
    ("combustion.comb_eff", 1.01, None),
    ("combustion.premix_prep_frac", 1.01, None),
]
_RULES = (
    [(path, 0.0, None) for path in _paths(_POSITIVE)]
    + [(path, -0.01, None) for path in _paths(_NON_NEGATIVE)]
    + _OTHER
)


@pytest.mark.parametrize("path,value,key", _RULES, ids=[f"{p}={v}" for p, v, _ in _RULES])
def test_every_plant_rule_rejects_a_value_that_breaks_it(path: str, value: Any, key: str | None) -> None:
    named = key or path
    assert _error(path, value).startswith(f"{SOURCE}: {named}: expected ")


@pytest.mark.parametrize(
    "path,values",
    [
        ("cylinders.fuel_rel_offset", [0.02, -0.015, 0.025, -0.02, 0.0]),
        ("cylinders.coolant_offset_K", [-3.0, -2.0, -0.5, 0.5, 2.0, 3.0, 4.0]),
        ("gas_exchange.exhaust_branch", [1, 1, 2, 2, 2]),
        ("intake_mixing.jet_pattern", [0.5, -0.5, 0.0, 0.0, 0.0]),
    ],
)
def test_a_per_cylinder_list_of_the_wrong_length_names_the_key_and_the_count(path: str, values: list) -> None:
    expected = f"{SOURCE}: {path}: expected 6 values (one per cylinder), got {len(values)}"
    assert _error(path, values) == expected


@pytest.mark.parametrize("path", ["geometry.firing_order", "intake_mixing.runner_position"])
def test_an_order_that_is_no_permutation_of_the_cylinders_is_rejected(path: str) -> None:
    text = _error(path, [1, 5, 3, 6, 2, 2])
    assert text.startswith(f"{SOURCE}: {path}: expected a permutation of 1..6 (each cylinder once")
    assert text.endswith("got [1, 5, 3, 6, 2, 2]")


def test_the_firing_order_follows_the_number_of_cylinders() -> None:
    text = _error("geometry.firing_order", [1, 2, 3, 4])
    assert text.startswith(f"{SOURCE}: geometry.firing_order: expected a permutation of 1..6")


def test_an_unknown_key_is_named_with_its_section_and_the_allowed_keys() -> None:
    data = _shipped()
    data["walls"]["coolant_C"] = 90.0
    allowed = "capacity_J_per_K, coolant_K, initial_K, resistance_K_per_W"
    with pytest.raises(
        PlantConfigError, match=rf"^x.yaml: walls.coolant_C: unknown key; allowed: {allowed}$"
    ):
        parse_engine_config(data, SOURCE)


def test_the_engine_file_holds_no_control_model_coefficients() -> None:
    """The true states x1, x2 are the bench's (in the controller model's coordinates), not the plant's."""
    data = _shipped()
    assert "truth_states" not in data
    data["truth_states"] = {"c12": 0.0756, "c17": 0.628}
    with pytest.raises(PlantConfigError, match=r"^x.yaml: truth_states: unknown key; allowed: "):
        parse_engine_config(data, SOURCE)


def test_an_unknown_section_and_a_missing_key_are_rejected() -> None:
    data = _shipped()
    data["turbo"] = {}
    with pytest.raises(PlantConfigError, match=r"^x.yaml: turbo: unknown key; allowed: "):
        parse_engine_config(data, SOURCE)
    data = _shipped()
    del data["injection"]["n_holes"]
    with pytest.raises(PlantConfigError, match=r"^x.yaml: injection.n_holes: missing \(required keys: "):
        parse_engine_config(data, SOURCE)


@pytest.mark.parametrize(
    "path,value,problem",
    [
        ("airpath.T_w", math.nan, "expected a number in 250..600 K, got nan"),
        ("combustion.tau_A_ms", math.inf, "expected a number in > 0 and <= 100 ms, got inf"),
        ("valves.intake_count", 2.5, "expected an integer in 1..4, got 2.5"),
        ("walls.coolant_K", "363", "expected a number in 230..420 K, got '363'"),
        ("airpath.c_vol", [1.0, 2.0], "expected 3 values, got 2: [1.0, 2.0]"),
    ],
)
def test_a_value_of_the_wrong_kind_is_named(path: str, value: Any, problem: str) -> None:
    assert _error(path, value) == f"{SOURCE}: {path}: {problem}"


def test_the_name_must_be_a_string() -> None:
    data = _shipped()
    data["name"] = 13
    with pytest.raises(PlantConfigError, match=r"^x.yaml: name: expected a string, got 13$"):
        parse_engine_config(data, SOURCE)


def test_an_engine_file_error_names_the_file(tmp_path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"base": "maxxforce13", "walls": {"capacity_J_per_K": -1.0}}))
    problem = r"expected > 0 and <= 1e\+06 J/K, got -1.0$"
    with pytest.raises(PlantConfigError, match=rf"bad.yaml: walls.capacity_J_per_K: {problem}"):
        load_engine_config(path)


def test_the_air_path_displacement_must_be_the_geometrys() -> None:
    """A variant that changes bore or stroke must not keep the old air-path V_d (one fact, one value)."""
    data = _shipped()
    _set(data, "geometry.bore_m", 0.13)
    with pytest.raises(PlantConfigError) as info:
        parse_engine_config(data, SOURCE)
    assert str(info.value).startswith(f"{SOURCE}: airpath.V_d: expected the geometry's displacement ")
    assert str(info.value).endswith("got 0.012419")
    _set(data, "airpath.V_d", 6 * math.pi / 4 * 0.13**2 * 0.166)
    parse_engine_config(data, SOURCE)
