"""Neither node, nor the codec, nor a python-can logger raises on any frame a CAN bus can carry
(property-based: random ids of both formats, lengths, payloads, remote and error frames, and our own
ids with random payloads)."""

from __future__ import annotations

from pathlib import Path

import can
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dbc import Codec, CodecError
from transport.bus import can_carry

OWN_IDS = [spec.frame_id for spec in Codec.default().specs.values()]


@st.composite
def frames(draw) -> can.Message:
    extended = draw(st.booleans())
    if extended and draw(st.booleans()):
        can_id = draw(st.sampled_from(OWN_IDS)) ^ (draw(st.integers(0, 7)) << 26)  # ours, any priority
    else:
        can_id = draw(st.integers(0, 0x1FFFFFFF if extended else 0x7FF))
    kind = draw(st.sampled_from(["data", "data", "data", "remote", "error"]))
    if kind == "remote":
        return can.Message(arbitration_id=can_id, is_extended_id=extended, is_remote_frame=True,
                           dlc=draw(st.integers(0, 8)))  # fmt: skip
    data = draw(st.binary(min_size=0, max_size=8))
    error = kind == "error"
    return can.Message(arbitration_id=can_id, is_extended_id=extended, data=data, is_error_frame=error)


@given(frames())
@settings(max_examples=300, deadline=None)
def test_the_codec_names_and_decodes_any_frame_or_raises_only_its_own_error(msg: can.Message) -> None:
    assert can_carry(msg)
    codec = Codec.default()
    name = codec.name_of(msg.arbitration_id)
    try:
        decoded = codec.decode(msg)
    except CodecError:
        return
    assert name is not None and decoded.name == name


@given(st.lists(frames(), min_size=1, max_size=40))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_both_nodes_take_any_frames_and_log_them_in_every_format(
    tmp_path: Path, batch: list[can.Message]
) -> None:
    from controller.model import load_model
    from controller.node import ControllerNode
    from controller.supervisor import ControllerConfig, LawName
    from emulator.config import load_engine_file
    from emulator.node import EngineNode
    from emulator.plant import Engine
    from tests.emulator.conftest import FakeBus, FakeClock, make_scenario
    from tests.test_restarts import _ListBus

    plant, ecu = load_engine_file()
    for suffix in (".blf", ".asc", ".log", ".csv"):
        with can.Logger(str(tmp_path / f"x{suffix}")) as logger:
            engine = EngineNode(FakeBus(FakeClock()), Codec(), Engine(plant, seed=0), make_scenario(1.0),
                                ecu, listener=logger, clock=FakeClock())  # fmt: skip
            controller = ControllerNode(_ListBus([]), Codec(), load_model(), ControllerConfig(),
                                        LawName.ADAPTIVE, listener=logger)  # fmt: skip
            for msg in batch:
                engine._on_frame(msg)
                controller.on_frame(msg)
