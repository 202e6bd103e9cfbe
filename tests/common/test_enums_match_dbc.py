"""The nodes' wire enums are the DBC's value tables: same names (UPPER_SNAKE of the DBC's CamelCase)
and the same values, read through the codec, so the DBC stays the single source of truth."""

from __future__ import annotations

import enum
import re

import pytest

from controller.modes import Fault, Mode
from dbc import Codec
from emulator.frames import SoiSource
from emulator.node import SimMode


def upper_snake(dbc_name: str) -> str:
    """``FeedforwardFallback`` -> ``FEEDFORWARD_FALLBACK``, ``PID`` -> ``PID``."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", dbc_name).upper()


@pytest.fixture(scope="module")
def codec() -> Codec:
    return Codec.default()


@pytest.mark.parametrize(
    ("members", "message", "signal"),
    [
        (Mode, "SOI_CMD", "Mode"),
        (Mode, "CTRL_STATUS", "Mode"),
        (SoiSource, "COMBUSTION", "SoiSource"),
        (SimMode, "ENGINE_STATUS", "SimMode"),
    ],
    ids=lambda v: v if isinstance(v, str) else v.__name__,
)
def test_the_enum_is_the_dbcs_value_table(
    codec: Codec, members: type[enum.IntEnum], message: str, signal: str
) -> None:
    table = codec.choices(message, signal)
    assert table, f"{message}.{signal} has no VAL_ table"
    assert {value: members[upper_snake(name)] for value, name in table.items()} == {
        int(m): m for m in members
    }


def test_every_fault_bit_is_described_on_the_ctrl_status_faults_signal(codec: Codec) -> None:
    signal = codec.database.get_message_by_name("CTRL_STATUS").get_signal_by_name("Faults")
    comment = (signal.comment or "").lower()
    bits = [flag for flag in Fault if flag]
    assert [int(flag).bit_length() - 1 for flag in bits] == list(range(len(bits)))
    for index in range(len(bits)):
        assert f"bit {index} " in comment
    assert f"bit {len(bits)} " not in comment
    assert max(int(flag) for flag in bits) <= codec.maximum("CTRL_STATUS", "Faults")


def test_the_firing_order_bit_is_the_one_the_dbc_describes_as_such(codec: Codec) -> None:
    comment = codec.database.get_message_by_name("CTRL_STATUS").get_signal_by_name("Faults").comment
    bit = int(Fault.FIRING_ORDER).bit_length() - 1
    assert f"bit {bit} COMBUSTION frames arrive in another order" in comment
