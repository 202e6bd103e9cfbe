"""The bus contract on a real SocketCAN vcan0: codec frames between processes, candump + cantools,
and cangen noise that the receiver ignores without errors."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time

import can
import pytest

from dbc import Codec, E2EReceiver

CHANNEL = "vcan0"

SENDER = r"""
import sys
import can
from dbc import Codec
codec = Codec()
with can.Bus(interface="socketcan", channel="vcan0") as bus:
    for cycle in range(1, 11):
        values = {"Cylinder": 1 + cycle % 6, "Cycle": cycle, "CA50": 8.0 + cycle / 100,
                  "SOI": -5.0, "CA50Valid": 1, "SoiSource": 0}
        bus.send(codec.encode("COMBUSTION", values))
        bus.send(codec.encode("EEC1", {"EngineTorqueMode": 0, "DriversDemandEngPercentTorque": 10,
                                       "ActualEngPercentTorque": 10, "EngineSpeed": 700.0,
                                       "SrcAddrssOfCtrllngDvcFrEngCtrl": 0xF9}))
print("sent")
"""


def _recv_all(bus: can.BusABC, n: int, timeout_s: float = 10.0) -> list[can.Message]:
    out: list[can.Message] = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        msg = bus.recv(0.5)
        if msg is not None:
            out.append(msg)
    return out


def test_frames_encoded_by_one_process_are_decoded_by_another(codec: Codec) -> None:
    with can.Bus(interface="socketcan", channel=CHANNEL) as bus:
        proc = subprocess.Popen([sys.executable, "-c", SENDER])
        frames = _recv_all(bus, 20)
        assert proc.wait(30) == 0
    decoded = [codec.decode(m) for m in frames]
    combustion = [d for d in decoded if d.name == "COMBUSTION"]
    assert [round(d.signals["CA50"], 2) for d in combustion] == [
        round(8.0 + c / 100, 2) for c in range(1, 11)
    ]
    assert all(d.signals["EngineSpeed"] == 700.0 for d in decoded if d.name == "EEC1")
    rx = E2EReceiver()
    spec = codec.spec("COMBUSTION")
    assert [
        rx.check(m.arbitration_id, bytes(m.data), spec.e2e_data_id)
        for m in frames
        if codec.name_of(m.arbitration_id) == "COMBUSTION"
    ] == [None] * 10  # noqa: E501


@pytest.mark.skipif(shutil.which("candump") is None, reason="can-utils not installed")
def test_candump_capture_decodes_with_cantools_and_our_dbc(codec: Codec, tmp_path) -> None:
    dump = subprocess.Popen(["candump", "-L", "-n", "20", CHANNEL], stdout=subprocess.PIPE, text=True)
    time.sleep(0.5)
    assert subprocess.run([sys.executable, "-c", SENDER], check=True).returncode == 0
    out, _ = dump.communicate(timeout=30)
    decoded = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(codec.path)],
        input=out, capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert decoded.count("EngineSpeed: 700.0 rpm") == 10
    assert decoded.count("COMBUSTION(") == 10
    assert re.search(r"CA50: 8\.0(49|5)\d* deg", decoded)  # cycle 5: 8.05 CAD through the 0.01 CAD scaling


@pytest.mark.skipif(shutil.which("cangen") is None, reason="can-utils not installed")
def test_cangen_noise_is_ignored_by_the_receiver_without_errors(codec: Codec) -> None:
    """Random IDs, DLCs and payloads (including our own IDs) never crash decoding or pass E2E."""
    noise = subprocess.Popen(
        ["cangen", CHANNEL, "-g", "1", "-e", "-I", "r", "-L", "r", "-D", "r", "-n", "400"]
    )
    own = subprocess.Popen(  # our own COMBUSTION id with random payloads and lengths
        ["cangen", CHANNEL, "-g", "1", "-e", "-I", "0CFF2000", "-L", "r", "-D", "r", "-n", "200"]
    )
    rx = E2EReceiver()
    spec = codec.spec("COMBUSTION")
    seen = accepted = unknown = 0
    with can.Bus(interface="socketcan", channel=CHANNEL) as bus:
        deadline = time.monotonic() + 20
        while (noise.poll() is None or own.poll() is None or seen < 600) and time.monotonic() < deadline:
            msg = bus.recv(0.5)
            if msg is None:
                continue
            seen += 1
            name = codec.name_of(msg.arbitration_id) if msg.is_extended_id else None
            if name is None:
                unknown += 1
            elif (
                name == "COMBUSTION"
                and rx.check(msg.arbitration_id, bytes(msg.data), spec.e2e_data_id) is None
            ):
                accepted += 1
    assert noise.wait(5) == 0 and own.wait(5) == 0
    assert seen >= 590  # vcan is lossless; allow a few frames before the socket opened
    assert unknown > 0
    assert accepted <= 2  # a random payload passes CRC-8 with probability 1/256
    assert sum(rx.rejections.values()) >= 190
