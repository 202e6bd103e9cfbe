"""Our J1939 services against the Linux kernel's J1939 stack (``can-j1939``) on vcan0: a kernel socket
claims an address beside the running nodes, requests our PGNs and gets the answers (the identifications
reassembled by the kernel's transport protocol), receives a DM1 with several DTCs through the kernel's
BAM reassembly, and takes the controller's and the engine's addresses with a higher-priority NAME.
The nodes run as two processes in realtime (their status channel tells when they are ready)."""

from __future__ import annotations

import json
import socket
import struct
import time
from pathlib import Path

import can
import pytest

from bench.nodes import NodeProcess
from dbc import Codec
from j1939 import Diagnostics

CHANNEL = "vcan0"
REPO = Path(__file__).resolve().parents[2]
BUS = ["--interface", "socketcan", "--channel", CHANNEL]
CASE1 = str(REPO / "scenarios" / "case1.yaml")
SOL_CAN_J1939 = getattr(socket, "SOL_CAN_BASE", 100) + getattr(socket, "CAN_J1939", 7)
TOOL_ADDRESS = 0xF1
TOOL_NAME = (1 << 60) | (129 << 40) | 0x1234  #: on-highway, function 129, identity 0x1234
FAULTS = ["--fault", "signal:EEC1:EngineSpeed:stuck=true:start_s=1", "--fault", "stop:IC1:start_s=1"]


def _kernel_j1939() -> None:
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_DGRAM, socket.CAN_J1939)
    except (AttributeError, OSError) as exc:
        pytest.fail(f"no kernel J1939 stack (can-j1939 not loaded?): {exc}", pytrace=False)
    s.close()


class KernelEcu:
    """A controller application on the kernel's J1939 stack: bound to a NAME and an address."""

    def __init__(self, name: int, address: int, pgns: tuple[int, ...] = ()) -> None:
        _kernel_j1939()
        self.name = name
        self.sock = socket.socket(socket.AF_CAN, socket.SOCK_DGRAM, socket.CAN_J1939)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        if pgns:  # struct j1939_filter {u64 name, name_mask; u32 pgn, pgn_mask; u8 addr, addr_mask}
            filters = b"".join(struct.pack("=QQIIBB6x", 0, 0, p, 0x3FFFF, 0, 0) for p in pgns)
            self.sock.setsockopt(SOL_CAN_J1939, socket.SO_J1939_FILTER, filters)
        self.sock.bind((CHANNEL, name, socket.J1939_NO_PGN, address))

    def claim(self) -> None:
        to_all = (CHANNEL, socket.J1939_NO_NAME, socket.J1939_PGN_ADDRESS_CLAIMED, socket.J1939_NO_ADDR)
        self.sock.sendto(self.name.to_bytes(8, "little"), to_all)

    def request(self, pgn: int, destination: int = socket.J1939_NO_ADDR) -> None:
        self.sock.sendto(pgn.to_bytes(3, "little"),
                         (CHANNEL, socket.J1939_NO_NAME, socket.J1939_PGN_REQUEST, destination))  # fmt: skip

    def receive(self, pgn: int, source: int | None = None, timeout_s: float = 20.0,
                minimum_bytes: int = 0) -> tuple[bytes, int]:  # fmt: skip
        """The next message of ``pgn`` (from ``source``) with at least ``minimum_bytes``: (data, source)."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            self.sock.settimeout(left)
            try:
                data, (_, _, got_pgn, got_address) = self.sock.recvfrom(1785)
            except TimeoutError:
                break
            if got_pgn == pgn and source in (None, got_address) and len(data) >= minimum_bytes:
                return data, got_address
        raise AssertionError(f"no PGN {pgn} from {source} within {timeout_s} s")

    def close(self) -> None:
        self.sock.close()


def _start(tmp_path: Path, duration_s: float, extra: list[str]) -> tuple[NodeProcess, NodeProcess]:
    controller = NodeProcess("controller", ["--summary", str(tmp_path / "controller.json"), *BUS])
    controller.wait_for("ready")
    args = ["--scenario", CASE1, "--mode", "realtime", "--duration", str(duration_s)]
    emulator = NodeProcess("emulator", [*args, "--summary", str(tmp_path / "emulator.json"), *extra, *BUS])
    emulator.wait_for("ready")
    return controller, emulator


def _finish(tmp_path: Path, controller: NodeProcess, emulator: NodeProcess) -> tuple[dict, dict]:
    try:
        emulator.wait_for("done", timeout_s=180)
    finally:
        emulator.stop()
        controller.stop()
    return (json.loads((tmp_path / "emulator.json").read_text()),
            json.loads((tmp_path / "controller.json").read_text()))  # fmt: skip


def test_the_kernel_stack_claims_requests_and_reassembles_our_dm1_beside_our_nodes(tmp_path: Path) -> None:
    codec = Codec.default()
    pgns = (60928, 59392, 61444, 65259, 65242, 65226)
    tool = KernelEcu(TOOL_NAME, TOOL_ADDRESS, pgns)
    controller, emulator = _start(tmp_path, 14.0, FAULTS)
    try:
        tool.claim()
        tool.request(60928)  # everybody's address claim (allowed before our own claim has settled)
        time.sleep(0.3)  # the kernel holds our other traffic for 250 ms after the claim, as we do
        claims = {}
        while len(claims) < 2:
            data, source = tool.receive(60928)
            claims[source] = int.from_bytes(data, "little")
        assert (claims[0x00] >> 40) & 0xFF == 0 and (claims[0x27] >> 40) & 0xFF == 130  # engine, controller
        tool.request(65259, 0x00)
        component, _ = tool.receive(65259, 0x00, minimum_bytes=9)  # > 8 bytes: the kernel reassembled the BAM
        assert component == b"Navistar*Maxxforce 13 HIL*1*1*"
        tool.request(65242, 0x27)
        software, _ = tool.receive(65242, 0x27)
        assert software[0] == 1 and software[1:].decode("ascii").endswith("*")
        tool.request(61444)  # EEC1, globally
        eec1, _ = tool.receive(61444, 0x00, timeout_s=5)
        assert len(eec1) == 8
        tool.request(0xFEAA, 0x00)  # nobody sends it
        deadline = time.monotonic() + 20
        while True:
            nack, _ = tool.receive(59392, 0x00, timeout_s=max(0.1, deadline - time.monotonic()))
            if nack[5:8] == (0xFEAA).to_bytes(3, "little"):
                break
        assert nack[0] == 1 and nack[4] == TOOL_ADDRESS
        dm1, _ = tool.receive(65226, 0x00, timeout_s=30, minimum_bytes=10)  # two or more DTCs: BAM
        lamps, dtcs = Diagnostics(codec).decode(dm1)
        found = {(spn, fmi) for spn, fmi, _ in dtcs}
        assert {(190, 2), (102, 9), (105, 9), (106, 9), (173, 9)} <= found
        assert lamps["AmberWarningLampStatus"] == 1
    finally:
        tool.close()
        engine, ctrl = _finish(tmp_path, controller, emulator)
    assert (engine["j1939"]["address"], ctrl["j1939"]["address"]) == (0x00, 0x27)
    assert engine["j1939"]["contentions_lost"] == ctrl["j1939"]["contentions_lost"] == 0
    assert engine["j1939"]["peers"][f"0x{TOOL_ADDRESS:02X}"] == f"0x{TOOL_NAME:016X}"
    assert engine["commands_accepted"] > 0 and engine["commands_rejected"].get("source_address", 0) == 0


def _watch(bus: can.BusABC, until: float, stop) -> list[can.Message]:
    """Frames of ``bus`` until ``stop(frames)`` is true or the monotonic time ``until``."""
    frames: list[can.Message] = []
    while time.monotonic() < until and not stop(frames):
        msg = bus.recv(0.2)
        if msg is not None:
            frames.append(msg)
    return frames


def test_higher_priority_names_move_the_controller_and_silence_the_engine(tmp_path: Path) -> None:
    """A kernel ECU claims 0x27 with a NAME that beats the controller's (the same function 130, not
    arbitrary-address capable, identity 0): the controller moves to 128 and commands from there no
    sooner than 250 ms later; another claims 0x00 with a NAME that beats the engine's: the engine sends
    Cannot Claim and goes silent. (Times are the watching socket's receive stamps and the wall clock at
    each claim, both epoch seconds; a busy guest may drop a frame on the watching socket, so the
    summaries, not single frames, carry the addresses.)"""
    codec = Codec.default()
    controller, emulator = _start(tmp_path, 12.0, [])
    thief_name, engine_thief_name = 1 << 60 | (130 << 40), 1 << 60
    try:
        with can.Bus(interface="socketcan", channel=CHANNEL) as watch:
            time.sleep(1.0)
            thief = KernelEcu(thief_name, 0x27)
            thief_at = time.time()
            thief.claim()

            def soi_from_128(frames: list[can.Message]) -> bool:
                return any(codec.name_of(m.arbitration_id) == "SOI_CMD" and m.arbitration_id & 0xFF == 128
                           for m in frames[-5:])  # fmt: skip

            moving = _watch(watch, time.monotonic() + 30, soi_from_128)
            engine_thief = KernelEcu(engine_thief_name, 0x00)
            engine_thief_at = time.time()
            engine_thief.claim()
            silencing = _watch(watch, time.monotonic() + 4, lambda frames: False)
            thief.close()
            engine_thief.close()
    finally:
        engine, ctrl = _finish(tmp_path, controller, emulator)
    soi_128 = [m.timestamp for m in moving if codec.name_of(m.arbitration_id) == "SOI_CMD"
               and m.arbitration_id & 0xFF == 128]  # fmt: skip
    assert (ctrl["j1939"]["address"], ctrl["j1939"]["contentions_lost"]) == (128, 1), ctrl["j1939"]
    assert soi_128 and soi_128[0] - thief_at >= 0.25  # the 250 ms rule after its new claim
    assert engine["j1939"]["state"] == "cannot_claim" and engine["j1939"]["address"] is None
    assert engine["j1939"]["frames"]["cannot_claim_sent"] >= 1  # from the null address 0xFE
    after = {codec.name_of(m.arbitration_id) for m in silencing
             if m.timestamp > engine_thief_at + 0.5 and m.arbitration_id & 0xFF == 0x00}  # fmt: skip
    assert not after & {"EEC1", "COMBUSTION", "DM1"}, after
