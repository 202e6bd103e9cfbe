"""The engine file's ecu: section is validated up front, with one-line errors."""

from __future__ import annotations

import math

import pytest

from emulator.ecu import EcuConfig, EcuConfigError, parse_ecu_config

TABLE = {"base_map_speed_rpm": [1200, 1500], "base_map_boost_bar": [1.5, 2.5]}


@pytest.mark.parametrize(
    "raw, message",
    [
        ({"base_soi_cad": 50}, "ecu.base_soi_cad: expected values inside soi_window_cad -20..5 CAD"),
        ({"base_soi_cad": [["x", -5], [-5, -5]], **TABLE}, "ecu.base_soi_cad: expected a number, or a table"),
        ({"base_soi_cad": [[-5, -5]], **TABLE}, "ecu.base_soi_cad: expected a number, or a table"),
        (
            {"base_soi_cad": [[-5], [-5]], "base_map_speed_rpm": ["a", 1500], "base_map_boost_bar": [2.0]},
            "ecu.base_map_speed_rpm: expected a list of numbers, strictly ascending",
        ),
        (
            {"base_soi_cad": [[-5], [-5]], "base_map_speed_rpm": [1500, 1500], "base_map_boost_bar": [2.0]},
            "strictly ascending",
        ),
        ({"soi_window_cad": [math.nan, 1.0]}, "ecu.soi_window_cad: expected [min, max]"),
        ({"soi_window_cad": [True, 3]}, "ecu.soi_window_cad: expected [min, max]"),
        ({"cmd_timeout_cycles": True}, "ecu.cmd_timeout_cycles: expected an integer in 1..1000, got True"),
        ({"soi_rate_cad_per_cycle": 50}, "ecu.soi_rate_cad_per_cycle: expected 0.01..40 CAD, got 50"),
        ({"soi_window_cad": [3, -3]}, "ecu.soi_window_cad: expected [min, max] with -30 <= min < max"),
        ({"latch_advance_cad": 10.0}, "ecu.latch_advance_cad: expected >= 20 CAD"),
        ({"bogus": 1}, "ecu.bogus: unknown key"),
    ],
)
def test_bad_ecu_settings_are_one_line_errors_naming_the_key(raw: dict, message: str) -> None:
    with pytest.raises(EcuConfigError) as info:
        parse_ecu_config(raw, "engine.yaml")
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(info.value).startswith("engine.yaml: ecu.")


def test_a_base_soi_table_interpolates_bilinearly_in_speed_and_boost() -> None:
    config = parse_ecu_config({"base_soi_cad": [[-5.0, -6.0], [-4.0, -5.0]], **TABLE}, "e.yaml")
    assert config.base_soi_at(1350.0, 2.0) == pytest.approx(-5.0)
    assert config.base_soi_at(1200.0, 1.5) == pytest.approx(-5.0)
    assert config.base_soi_at(2000.0, 3.0) == pytest.approx(-5.0)  # clamped at the table's corner


def test_defaults_are_the_documented_ones() -> None:
    config = EcuConfig()
    assert (config.controller_address, config.soi_window_cad, config.soi_rate_cad_per_cycle) == (
        0x27,
        (-20.0, 5.0),
        5.0,
    )
    assert (config.cmd_timeout_cycles, config.latch_advance_cad, config.lockstep_wait_s) == (3, 25.0, 1.0)
