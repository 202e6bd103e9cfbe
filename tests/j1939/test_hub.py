"""The engine's J1939 services on the embedded hub, seen by a python-can client as any J1939 tool sees
them: the claim, an answered and a refused request, DM1 with two DTCs as a BAM at the standard spacing."""

from __future__ import annotations

import threading
import time

import can

from dbc import Codec
from emulator.config import load_engine_file
from emulator.faults import FaultInjector, parse_fault
from emulator.node import EngineNode, SimMode
from emulator.plant import Engine
from j1939 import BamReassembler, Diagnostics
from j1939.config import EngineJ1939
from tests.emulator.conftest import make_scenario
from transport import ResilientBus

from .conftest import request

TOOL = 0xF1


def test_a_python_can_tool_on_the_hub_sees_claim_answers_nack_and_a_dm1_bam(hub_config: dict) -> None:
    codec = Codec()
    plant, ecu = load_engine_file()
    specs = [{"type": "stop", "message": m, "start_s": 0.2} for m in ("LFE1", "EGF1")]
    stops = [parse_fault(spec, "faults", codec) for spec in specs]
    faults = FaultInjector(codec, tuple(stops))
    frames: list[can.Message] = []
    with can.Bus(**hub_config) as tool:
        node = EngineNode(ResilientBus(hub_config), codec, Engine(plant, seed=0), make_scenario(2.6), ecu,
                          mode=SimMode.REALTIME, faults=faults, j1939=EngineJ1939())  # fmt: skip
        runner = threading.Thread(target=node.run, daemon=True)
        runner.start()
        deadline, asked = time.monotonic() + 30, False
        while runner.is_alive() and time.monotonic() < deadline:
            msg = tool.recv(0.05)
            if msg is None:
                continue
            frames.append(msg)
            if not asked and codec.name_of(msg.arbitration_id) == "EEC1":  # the claim has settled
                tool.send(request(65259, TOOL, 0x00))
                tool.send(request(0xFEAA, TOOL, 0x00))
                asked = True
        runner.join(10)
        node.bus.shutdown()
    names = [codec.name_of(m.arbitration_id) for m in frames]
    assert names[0] == "ADDRESS_CLAIMED" and frames[0].arbitration_id == 0x18EEFF00
    nacks = [codec.decode(m).signals for m in frames if codec.name_of(m.arbitration_id) == "ACKNOWLEDGEMENT"]
    fields = [(n["ControlByte"], n["AcknowledgedPGN"], n["AcknowledgedAddress"]) for n in nacks]
    assert fields == [(1, 0xFEAA, TOOL)]
    bam, done = BamReassembler(codec), {}
    for msg in frames:
        if (result := bam.on_frame(msg)) is not None:
            done.setdefault(result[1], []).append(result[2])
    assert done[65259] == [b"Navistar*Maxxforce 13 HIL*1*1*"]
    _, dtcs = Diagnostics(codec).decode(done[65226][-1])
    found = {(spn, fmi) for spn, fmi, _ in dtcs}
    assert {(183, 9), (2659, 9), (132, 9)} <= found  # LFE1 and EGF1 stale
    assert {(516170 + c, 31) for c in range(6)} <= found  # no controller: every cylinder on its base map
    dm1_packets = [m.timestamp for m in frames if m.arbitration_id == 0x1CEBFF00]
    gaps = [b - a for a, b in zip(dm1_packets, dm1_packets[1:], strict=False)]
    assert gaps and min(gaps) >= 0.045  # J1939-21: at least 50 ms between packets (hub receive times)
