"""The DBC's acceptance filters (python-can ``can_filters``) pass exactly the frames the codec names,
so a node that filters loses nothing of the contract and hears no foreign identifier; the nodes
apply them unless told to hear everything or given filters of their own."""

from __future__ import annotations

from pathlib import Path

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dbc import Codec
from transport import accept_only

CODEC = Codec.default()
REPO = Path(__file__).resolve().parents[1]
OWN_IDS = [spec.frame_id for spec in CODEC.specs.values()]


@pytest.fixture(scope="module")
def filtered_bus():
    bus = can.Bus(interface="virtual", channel="acceptance-test", can_filters=CODEC.acceptance_filters())
    yield bus
    bus.shutdown()


@given(can_id=st.integers(0, 0x1FFFFFFF), extended=st.booleans())
@settings(max_examples=2000, deadline=None)
def test_a_random_identifier_passes_the_filters_exactly_when_the_codec_names_it(
    filtered_bus, can_id: int, extended: bool
) -> None:
    can_id = can_id if extended else can_id & 0x7FF
    msg = can.Message(arbitration_id=can_id, is_extended_id=extended)
    named = extended and CODEC.name_of(can_id) is not None
    assert filtered_bus._matches_filters(msg) == named  # python-can's own filter semantics


@given(own=st.sampled_from(OWN_IDS), priority=st.integers(0, 7), source=st.integers(0, 0xFF),
       destination=st.integers(0, 0xFF))  # fmt: skip
@settings(max_examples=500, deadline=None)
def test_every_dbc_message_passes_at_any_priority_source_and_destination(
    filtered_bus, own: int, priority: int, source: int, destination: int
) -> None:
    can_id = (own & ~(0x7 << 26) & ~0xFF) | (priority << 26) | source
    if (can_id >> 16) & 0xFF < 240:  # PDU1: any destination
        can_id = (can_id & ~0xFF00) | (destination << 8)
    assert filtered_bus._matches_filters(can.Message(arbitration_id=can_id, is_extended_id=True))


def test_a_standard_11_bit_frame_never_passes(filtered_bus) -> None:
    assert not filtered_bus._matches_filters(can.Message(arbitration_id=0x004, is_extended_id=False))


def test_the_nodes_filter_by_default() -> None:
    config = accept_only({"interface": "socketcan", "channel": "vcan0"}, CODEC.acceptance_filters())
    assert config["can_filters"] == CODEC.acceptance_filters()


def test_receive_all_leaves_the_configuration_unfiltered() -> None:
    config = accept_only({"interface": "socketcan"}, CODEC.acceptance_filters(), receive_all=True)
    assert "can_filters" not in config


def test_filters_of_the_python_can_configuration_win() -> None:
    own = [{"can_id": 0x123, "can_mask": 0x7FF}]
    config = accept_only({"interface": "socketcan", "can_filters": own}, CODEC.acceptance_filters())
    assert config["can_filters"] == own


@pytest.mark.parametrize("node", ["emulator", "controller"])
def test_a_node_rejects_an_rt_priority_out_of_range_with_one_line(node: str, capsys) -> None:
    import importlib

    main = importlib.import_module(f"{node}.__main__").main
    args = ["--rt-priority", "0", "--check"] + (
        ["--scenario", str(REPO / "scenarios" / "case1.yaml")] if node == "emulator" else []
    )
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rt-priority: expected 1..99, but got 0" in err[0]
