"""The J1939 services inside the real nodes: key-on claim, DM1 of the engine's faults, the controller's
DM1, SOI_CMD only from the claimed controller, the controller following the engine's claim."""

from __future__ import annotations

import can

from controller.model import load_model
from controller.node import ControllerNode
from controller.supervisor import ControllerConfig, LawName
from dbc import Codec
from dbc import j1939 as ids
from emulator.config import load_engine_file
from emulator.faults import FaultInjector, parse_fault
from emulator.node import EngineNode, SimMode
from emulator.plant import Engine
from j1939 import BamReassembler, Diagnostics
from j1939.config import EngineJ1939
from tests.emulator.conftest import Commander, FakeBus, FakeClock, Recorder, make_scenario

from .conftest import claim_frame

CONTROLLER_NAME = (1 << 63) | (1 << 60) | (130 << 40) | 7  #: function 130, arbitrary-address capable


def run_engine(duration_s: float = 3.0, faults: list[dict] | None = None, responder=None,
               mode: SimMode = SimMode.LOCKSTEP):  # fmt: skip
    codec = Codec()
    plant, ecu = load_engine_file()
    clock = FakeClock()
    bus = FakeBus(clock, responder or Commander(codec))
    recorder = Recorder()
    injector = None
    if faults:
        specs = tuple(parse_fault(f, f"faults[{i}]", codec) for i, f in enumerate(faults))
        injector = FaultInjector(codec, specs)
    node = EngineNode(bus, codec, Engine(plant, seed=0), make_scenario(duration_s), ecu, mode=mode,
                      listener=recorder, clock=clock, faults=injector, j1939=EngineJ1939())  # fmt: skip
    summary = node.run()
    return node, summary, recorder.messages, bus


def dm1_dtcs(codec: Codec, frames: list[can.Message], after_s: float = 0.0) -> list[list[tuple[int, ...]]]:
    """Every DM1 the engine sent (single frame or BAM) as its DTC list."""
    diag, bam, out = Diagnostics(codec), BamReassembler(codec), []
    for msg in frames:
        if msg.is_rx or msg.timestamp < after_s:
            continue
        name = codec.name_of(msg.arbitration_id)
        if name == "DM1":
            out.append(diag.decode(bytes(msg.data))[1])
        elif name in ("TP_CM", "TP_DT") and (done := bam.on_frame(msg)) is not None and done[1] == 65226:
            out.append(diag.decode(done[2])[1])
    return out


def test_the_engine_claims_its_address_before_any_other_frame() -> None:
    _, _, log, _ = run_engine(1.0)
    sent = [Codec.default().name_of(m.arbitration_id) for m in log if not m.is_rx]
    assert sent[:2] == ["ADDRESS_CLAIMED", "REQUEST"] and sent.count("ADDRESS_CLAIMED") == 1


def test_realtime_normal_traffic_starts_250_ms_of_wall_time_after_the_claim() -> None:
    codec, clock_at = Codec.default(), {}

    def responder(msg: can.Message):
        clock_at.setdefault(codec.name_of(msg.arbitration_id), node_clock[0]())
        return []

    node_clock = [None]
    plant, ecu = load_engine_file()
    clock = FakeClock()
    node_clock[0] = clock
    node = EngineNode(FakeBus(clock, responder), Codec(), Engine(plant, seed=0), make_scenario(0.3), ecu,
                      mode=SimMode.REALTIME, clock=clock, j1939=EngineJ1939())  # fmt: skip
    node.run()
    assert clock_at["EEC1"] - clock_at["ADDRESS_CLAIMED"] >= 0.25


def test_a_stuck_speed_sensor_and_a_lost_ic1_show_in_dm1_with_their_spn_and_fmi() -> None:
    faults = [{"type": "signal", "message": "EEC1", "signal": "EngineSpeed", "stuck": True, "start_s": 1.0},
              {"type": "stop", "message": "IC1", "start_s": 1.0}]  # fmt: skip
    node, summary, log, _ = run_engine(3.5, faults)
    codec = Codec.default()
    last = dm1_dtcs(codec, log)[-1]
    assert (190, 2, 1) in last  # SPN 190 engine speed, FMI 2 erratic
    assert {(spn, fmi) for spn, fmi, _ in last} >= {(102, 9), (105, 9), (106, 9), (173, 9)}  # IC1's SPNs
    assert dm1_dtcs(codec, log)[0] == []  # before the faults
    assert summary["j1939"]["active_dtcs"] == [list(d) for d in last]


def test_a_silent_controller_sets_the_base_map_dtc_of_every_cylinder() -> None:
    codec = Codec.default()
    _, _, log, _ = run_engine(2.5, responder=lambda msg: [])
    base_map = {spn for spn, fmi, _ in dm1_dtcs(codec, log)[-1] if fmi == 31}
    assert base_map == {516170 + c - 1 for c in range(1, 7)}


def test_the_engine_accepts_soi_cmd_only_from_the_claimed_controller() -> None:
    """The controller claimed 0x80: commands from the configured 0x27 are rejected."""
    codec = Codec.default()
    commander_27, commander_80 = Commander(codec), Commander(codec)
    claimed = [False]

    def responder(msg: can.Message):
        if codec.name_of(msg.arbitration_id) == "ADDRESS_CLAIMED" and not claimed[0]:
            claimed[0] = True
            return [claim_frame(CONTROLLER_NAME, 0x80)]
        out = commander_27(msg)
        for cmd in commander_80(msg):
            cmd.arbitration_id = ids.with_source_address(cmd.arbitration_id, 0x80)
            out.append(cmd)
        return out

    _, summary, _, _ = run_engine(1.0, responder=responder)
    assert summary["commands_rejected"]["source_address"] == len(commander_27.sent)
    assert summary["commands_accepted"] == len(commander_80.sent) > 0
    assert summary["j1939"]["peers"] == {"0x80": f"0x{CONTROLLER_NAME:016X}"}


class _ListBus:
    def __init__(self) -> None:
        self.sent: list[can.Message] = []

    def send(self, msg: can.Message) -> bool:
        self.sent.append(msg)
        return True

    def recv(self, timeout=None):
        return None


def _controller(clock: FakeClock, law: LawName = LawName.FEEDFORWARD) -> tuple[ControllerNode, _ListBus]:
    bus = _ListBus()
    config = ControllerConfig()
    node = ControllerNode(bus, Codec(), load_model(), config, law, clock=clock, j1939=config.j1939)
    return node, bus


def _engine_frames(engine_address: int, codec: Codec) -> list[can.Message]:
    """Claimed engine frames: EEC1, AIRPATH and COMBUSTION of cycle 2 for every cylinder."""
    frames = []
    for name, values in (
        ("EEC1", {"EngineTorqueMode": 0, "DriversDemandEngPercentTorque": 0, "ActualEngPercentTorque": 0,
                  "EngineSpeed": 1200, "SrcAddrssOfCtrllngDvcFrEngCtrl": 249}),
        ("AIRPATH", {"IntakeManifoldPressure": 150, "IntakeManifoldTemp": 300, "IntakeO2Fraction": 0.2,
                     "ExhaustO2Fraction": 0.1, "EquivalenceRatio": 0.7}),
    ):  # fmt: skip
        frames.append(codec.encode(name, values, source_address=engine_address))
    for cylinder in (1, 5, 3, 6, 2, 4):
        values = {"Cylinder": cylinder, "Cycle": 2, "CA50": 8.0, "SOI": -6.0, "CA50Valid": 1, "SoiSource": 4}
        frames.append(codec.encode("COMBUSTION", values, source_address=engine_address))
    return frames


def test_the_controller_commands_the_engine_at_its_claimed_address() -> None:
    clock, codec = FakeClock(), Codec()
    node, bus = _controller(clock)
    node.poll(0.0)
    node.on_frame(claim_frame(EngineJ1939(address=0x05).name.value(codec), 0x05))
    clock.advance(0.3)
    for frame in _engine_frames(0x05, codec):
        node.on_frame(frame)
    soi = [m for m in bus.sent if codec.name_of(m.arbitration_id) == "SOI_CMD"]
    assert len(soi) == 6 and {(m.arbitration_id >> 8) & 0xFF for m in soi} == {0x05}
    assert {m.arbitration_id & 0xFF for m in soi} == {0x27}


def test_the_controller_ignores_engine_frames_from_an_address_the_engine_did_not_claim() -> None:
    clock, codec = FakeClock(), Codec()
    node, bus = _controller(clock)
    node.poll(0.0)
    node.on_frame(claim_frame(EngineJ1939().name.value(codec), 0x05))
    clock.advance(0.3)
    for frame in _engine_frames(0x00, codec):
        node.on_frame(frame)
    assert not [m for m in bus.sent if codec.name_of(m.arbitration_id) == "SOI_CMD"]
    assert node.stats.ignored["COMBUSTION.source_address"] == 6


def test_the_controller_sends_nothing_but_its_claim_within_250_ms() -> None:
    clock, codec = FakeClock(), Codec()
    node, bus = _controller(clock)
    node.poll(0.0)
    clock.advance(0.2)
    for frame in _engine_frames(0x00, codec):
        node.on_frame(frame)
    names = {codec.name_of(m.arbitration_id) for m in bus.sent}
    assert names == {"ADDRESS_CLAIMED", "REQUEST"} and node.stats.held_before_claim == 12


def test_the_controllers_dm1_carries_the_stale_ca50_of_its_cylinder() -> None:
    clock, codec = FakeClock(), Codec()
    node, bus = _controller(clock, LawName.ADAPTIVE)
    node.poll(0.0)
    clock.advance(0.3)
    sensors = _engine_frames(0x00, codec)[:2]
    for cycle in range(2, 8):  # only cylinder 1's COMBUSTION frames are lost from cycle 3 on
        for cylinder in (1, 5, 3, 6, 2, 4):
            if cycle > 2 and cylinder == 1:
                continue
            values = {"Cylinder": cylinder, "Cycle": cycle, "CA50": 8.0, "SOI": -6.0, "CA50Valid": 1,
                      "SoiSource": 0}  # fmt: skip
            node.on_frame(codec.encode("COMBUSTION", values))
        for frame in sensors:
            node.on_frame(frame)
        clock.advance(0.1)
    clock.advance(1.0)
    node.poll(0.0)
    dm1 = [m for m in bus.sent if codec.name_of(m.arbitration_id) == "DM1"]
    _, dtcs = node.j1939.diagnostics.decode(bytes(dm1[-1].data))
    assert [(s, f) for s, f, _ in dtcs] == [(516190, 9)]  # ca50_stale of cylinder 1


def _combustion_frames(codec: Codec, cycle: int, engine_address: int = 0x00) -> list[can.Message]:
    """COMBUSTION of one engine cycle, every cylinder in firing order (base map SOI)."""
    out = []
    for cylinder in (1, 5, 3, 6, 2, 4):
        values = {
            "Cylinder": cylinder,
            "Cycle": cycle,
            "CA50": 8.0,
            "SOI": -6.0,
            "CA50Valid": 1,
            "SoiSource": 4,
        }
        out.append(codec.encode("COMBUSTION", values, source_address=engine_address))
    return out


def _commanded_cycles(codec: Codec, sent: list[can.Message]) -> list[int]:
    return [
        int(codec.decode(m).signals["Cycle"]) for m in sent if codec.name_of(m.arbitration_id) == "SOI_CMD"
    ]


def _controller_commanding_a_running_engine(clock: FakeClock) -> tuple[ControllerNode, _ListBus, int]:
    """A settled controller that knows the engine's claim and commands its cycles 3 to 11."""
    codec = Codec()
    node, bus = _controller(clock)
    node.poll(0.0)
    engine_name = EngineJ1939().name.value(codec)
    node.on_frame(claim_frame(engine_name, 0x00))  # the answer to the controller's start-up request
    clock.advance(0.3)
    node.poll(0.0)
    for frame in _engine_frames(0x00, codec):
        node.on_frame(frame)
    for cycle in range(3, 11):
        clock.advance(0.1)
        for frame in _combustion_frames(codec, cycle):
            node.on_frame(frame)
    assert _commanded_cycles(codec, bus.sent)[-6:] == [11] * 6
    bus.sent.clear()
    return node, bus, engine_name


def test_an_unasked_claim_of_the_engine_restarts_the_controller_and_its_first_cycle_is_commanded() -> None:
    clock = FakeClock()
    node, bus, engine_name = _controller_commanding_a_running_engine(clock)
    clock.advance(1.0)  # the engine ECU reboots: it claims its address at power-up (J1939-81)
    node.on_frame(claim_frame(engine_name, 0x00))
    assert node.summary(1.0)["engine_restarts"] == 1
    clock.advance(0.3)
    new_engine = Codec()  # a new engine process: its E2E alive counters start again
    for frame in _combustion_frames(new_engine, 2):
        node.on_frame(frame)
    assert _commanded_cycles(new_engine, bus.sent) == [3] * 6  # at once: no frame spent on confirming


def test_a_claim_answering_a_request_for_address_claimed_is_not_an_engine_restart() -> None:
    from .conftest import request

    clock = FakeClock()
    node, bus, engine_name = _controller_commanding_a_running_engine(clock)
    clock.advance(1.0)
    node.on_frame(request(60928, source=0xF9))  # a service tool asks every node for its claim
    clock.advance(0.05)
    node.on_frame(claim_frame(engine_name, 0x00))
    assert node.summary(1.0)["engine_restarts"] == 0
