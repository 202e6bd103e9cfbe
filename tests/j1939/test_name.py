"""The NAME (J1939-81): field positions are the DBC's ADDRESS_CLAIMED layout, lower NAME wins."""

from __future__ import annotations

import pytest

from dbc import Codec
from j1939 import Name
from j1939.config import ControllerJ1939, EngineJ1939


@pytest.mark.parametrize(
    "field, value, bit",
    [("identity_number", 1, 0), ("manufacturer_code", 1, 21), ("ecu_instance", 1, 32),
     ("function_instance", 1, 35), ("function", 1, 40), ("vehicle_system", 1, 49),
     ("vehicle_system_instance", 1, 56), ("industry_group", 1, 60), ("arbitrary_address_capable", True, 63)],
)  # fmt: skip
def test_each_name_field_sits_at_its_j1939_81_bit(codec: Codec, field: str, value: int, bit: int) -> None:
    base = Name(industry_group=0)
    assert Name(**{**base.__dict__, field: value}).value(codec) == 1 << bit


def test_the_engine_name_is_function_0_on_highway_and_not_arbitrary_address_capable(codec: Codec) -> None:
    name = EngineJ1939().name
    assert (name.function, name.industry_group, name.arbitrary_address_capable) == (0, 1, False)
    assert name.value(codec) == (1 << 60) | 1  # on-highway, identity 1


def test_the_controller_name_loses_to_the_engine_name(codec: Codec) -> None:
    """Function 130 and arbitrary-address capability make it numerically larger: lower priority."""
    assert ControllerJ1939().name.value(codec) > EngineJ1939().name.value(codec)


def test_a_name_round_trips_through_its_address_claim_frame(codec: Codec) -> None:
    name = Name(identity_number=123456, manufacturer_code=77, ecu_instance=2, function_instance=3,
                function=130, vehicle_system=5, vehicle_system_instance=6, industry_group=1,
                arbitrary_address_capable=True)  # fmt: skip
    frame = codec.encode("ADDRESS_CLAIMED", name.signals())
    assert Name.from_frame(codec, frame) == name


def test_a_name_field_out_of_range_is_refused() -> None:
    with pytest.raises(ValueError, match="identity_number: expected 0..2097151"):
        Name(identity_number=1 << 21)


def test_a_controller_file_that_sets_one_name_field_keeps_the_controllers_other_defaults(tmp_path) -> None:
    from controller.config import load_controller_config

    path = tmp_path / "controller.yaml"
    path.write_text("j1939:\n  name:\n    identity_number: 7\n")
    name = load_controller_config(path).j1939.name
    assert (name.identity_number, name.function, name.arbitrary_address_capable) == (7, 130, True)


def test_a_name_field_out_of_range_in_a_file_is_one_line_naming_its_path(tmp_path) -> None:
    from controller.config import ConfigError, load_controller_config

    path = tmp_path / "controller.yaml"
    path.write_text("j1939:\n  name:\n    ecu_instance: 9\n")
    with pytest.raises(ConfigError, match=r"j1939\.name\.ecu_instance: expected 0\.\.7") as err:
        load_controller_config(path)
    assert "\n" not in str(err.value)


def test_the_identity_option_replaces_only_the_identity_of_the_nodes_name() -> None:
    import argparse

    from j1939.cli import J1939ArgumentError, apply_j1939_arguments

    config = apply_j1939_arguments(
        argparse.Namespace(j1939_address=None, j1939_identity=42), ControllerJ1939()
    )
    assert (config.name.identity_number, config.name.function) == (42, 130)
    with pytest.raises(J1939ArgumentError, match="--j1939-identity: expected 0..2097151"):
        apply_j1939_arguments(argparse.Namespace(j1939_address=None, j1939_identity=1 << 21), EngineJ1939())
