"""Replay: a recorded lockstep run's bus log, played into ControllerNode.on_frame in order
(python-can player semantics via ``can.LogReader``), yields the specified SOI_CMD stream."""

from __future__ import annotations

import collections
import random
from pathlib import Path

import can
import pytest

from controller.config import DEFAULT_FIRING_ORDER as FIRING_ORDER
from controller.model import load_model
from controller.node import ControllerNode
from controller.supervisor import ControllerConfig, LawName, Mode
from dbc import Codec
from emulator.config import load_engine_file
from emulator.node import EngineNode, SimMode
from emulator.plant import Engine
from emulator.scenario import parse_scenario

CONTROLLER_FRAMES = {"SOI_CMD", "CTRL_STATUS"}
DURATION_S = 1.5
LAW_MODE = {LawName.ADAPTIVE: Mode.ADAPTIVE, LawName.FEEDFORWARD: Mode.FEEDFORWARD, LawName.PID: Mode.PID,
            LawName.HYBRID: Mode.HYBRID}  # fmt: skip


class MemoryBus:
    def __init__(self, on_send=None) -> None:
        self.sent: list[can.Message] = []
        self.inbox: collections.deque[can.Message] = collections.deque()
        self.on_send = on_send
        self.send_errors = self.recv_errors = self.reopens = 0
        self.last_error = ""

    def send(self, msg: can.Message) -> bool:
        self.sent.append(msg)
        if self.on_send is not None:
            self.on_send(msg)
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.inbox.popleft() if self.inbox else None


def new_controller(law: LawName) -> tuple[ControllerNode, MemoryBus]:
    bus = MemoryBus()
    return ControllerNode(bus, Codec(), load_model(), ControllerConfig(), law), bus


def record_lockstep_run(path: Path, law: LawName) -> list[bytes]:
    """Engine and controller in one process (in-memory buses); returns the live SOI_CMD payloads."""
    controller, controller_bus = new_controller(law)
    engine_bus = MemoryBus(on_send=controller.on_frame)
    controller_bus.on_send = engine_bus.inbox.append
    plant, ecu = load_engine_file()
    point = {"t": 0, "speed_rpm": 1200, "charge_temp_K": 300, "boost_bar": 1.5, "phi": 0.7, "egr": 0.25,
             "ca50_ref": 8}  # fmt: skip
    scenario = parse_scenario({"name": "replay", "duration_s": DURATION_S, "setpoints": [point]})
    logger = can.Logger(str(path))
    try:
        EngineNode(
            engine_bus, Codec(), Engine(plant, seed=3), scenario, ecu, mode=SimMode.LOCKSTEP, listener=logger
        ).run()
    finally:
        logger.stop()
    return [
        bytes(m.data) for m in controller_bus.sent if controller.codec.name_of(m.arbitration_id) == "SOI_CMD"
    ]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> dict[LawName, tuple[Path, list[bytes]]]:
    out = {}
    for law in LawName:
        path = tmp_path_factory.mktemp("replay") / f"{law.value}.blf"
        out[law] = (path, record_lockstep_run(path, law))
    return out


def engine_frames(path: Path) -> list[can.Message]:
    codec = Codec.default()
    with can.LogReader(str(path)) as reader:
        return [m for m in reader if codec.name_of(m.arbitration_id) not in CONTROLLER_FRAMES]


def replay(frames: list[can.Message], law: LawName) -> tuple[ControllerNode, list[can.Message]]:
    node, bus = new_controller(law)
    for msg in frames:
        node.on_frame(msg)
    return node, [m for m in bus.sent if node.codec.name_of(m.arbitration_id) == "SOI_CMD"]


@pytest.mark.parametrize("law", list(LawName))
def test_replayed_log_gives_one_soi_cmd_per_cylinder_per_cycle_from_cycle_3_for_the_next_cycle(
    recordings, law: LawName
) -> None:
    frames = engine_frames(recordings[law][0])
    node, commands = replay(frames, law)
    reported = [
        node.codec.decode(m).signals for m in frames if node.codec.name_of(m.arbitration_id) == "COMBUSTION"
    ]
    assert len(reported) >= 6 * 12
    keys = [(int(s["Cylinder"]), int(s["Cycle"])) for s in (node.codec.decode(m).signals for m in commands)]
    assert len(keys) == len(set(keys))
    # the report of (cylinder, k) triggers the command for (cylinder, k + 1), from k + 1 = 3 on
    expected = [(int(s["Cylinder"]), int(s["Cycle"]) + 1) for s in reported if int(s["Cycle"]) + 1 >= 3]
    assert keys == expected
    assert {c for c, _ in keys} == set(FIRING_ORDER)


@pytest.mark.parametrize("law", list(LawName))
def test_replayed_commands_carry_the_law_as_mode_stay_in_the_window_and_respect_the_rate_limit(
    recordings, law: LawName
) -> None:
    node, commands = replay(engine_frames(recordings[law][0]), law)
    config = node.config
    lo_cad, hi_cad = config.soi_window_cad
    previous = {c: config.base_soi_cad for c in FIRING_ORDER}
    for msg in commands:
        s = node.codec.decode(msg).signals
        cylinder, soi_cad = int(s["Cylinder"]), float(s["SOI"])
        if int(s["Cycle"]) == 3:
            # start-up: until fuelled exhaust reaches the O2 sensor, Eq. (1) has no EGR -> HOLD
            assert int(s["Mode"]) in (LAW_MODE[law], Mode.HOLD)
        else:
            assert int(s["Mode"]) == LAW_MODE[law]
        assert lo_cad - 0.005 <= soi_cad <= hi_cad + 0.005
        assert abs(soi_cad - previous[cylinder]) <= config.soi_rate_cad_per_cycle + 0.011
        previous[cylinder] = soi_cad


@pytest.mark.parametrize("law", list(LawName))
def test_replay_reproduces_the_live_runs_soi_cmd_payloads_byte_for_byte(recordings, law: LawName) -> None:
    path, live = recordings[law]
    _, commands = replay(engine_frames(path), law)
    assert [bytes(m.data) for m in commands] == live


@pytest.mark.parametrize("law", list(LawName))
def test_sim_truth_is_ignored_garbage_truth_frames_leave_soi_cmd_payloads_byte_identical(
    recordings, law: LawName
) -> None:
    codec = Codec.default()
    frames = engine_frames(recordings[law][0])
    truth_id = codec.spec("SIM_TRUTH").frame_id
    without = [m for m in frames if codec.name_of(m.arbitration_id) != "SIM_TRUTH"]
    rng = random.Random(1)
    garbage = []
    for msg in without:
        garbage.append(msg)
        if codec.name_of(msg.arbitration_id) == "COMBUSTION":
            for _ in range(2):
                garbage.append(
                    can.Message(arbitration_id=truth_id, data=rng.randbytes(8), timestamp=msg.timestamp)
                )
    assert len(without) < len(frames) < len(garbage) + 1
    _, clean = replay(without, law)
    node, noisy = replay(garbage, law)
    assert node.stats.ignored["SIM_TRUTH"] > 0
    assert [bytes(m.data) for m in noisy] == [bytes(m.data) for m in clean]
    _, recorded = replay(frames, law)  # with the real truth pages
    assert [bytes(m.data) for m in recorded] == [bytes(m.data) for m in clean]
