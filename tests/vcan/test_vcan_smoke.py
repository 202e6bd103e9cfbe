"""Smoke tests for a real SocketCAN vcan0 (self-contained: no project imports).

Skipped without vcan0, failed instead with HIL_REQUIRE_VCAN=1 (see conftest.py).
Run them with a vcan0 on any machine via:  .ci/vcan/with-vcan .venv/bin/python -m pytest -m vcan tests/vcan
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time

import can
import pytest

pytestmark = pytest.mark.vcan

VCAN_CHANNEL = "vcan0"  # conftest.py skips/fails every test here unless it can be opened

SENDER = r"""
import sys, can
arb_id, n = int(sys.argv[1], 0), int(sys.argv[2])
with can.Bus(interface="socketcan", channel=sys.argv[3]) as bus:
    for i in range(n):
        bus.send(can.Message(arbitration_id=arb_id, is_extended_id=True,
                             data=bytes([0xA5, i, 0, 0, 0, 0, 0x5A, 0xFF])))
print("sent", n)
"""


def test_frame_from_other_process_is_received():
    """A frame sent by a separate Python process arrives on vcan0 in this process."""
    arb_id, n = 0x18FEF117, 3
    with can.Bus(
        interface="socketcan",
        channel=VCAN_CHANNEL,
        can_filters=[{"can_id": arb_id, "can_mask": 0x1FFFFFFF, "extended": True}],
    ) as bus:
        proc = subprocess.run(
            [sys.executable, "-c", SENDER, hex(arb_id), str(n), VCAN_CHANNEL],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr
        got = []
        deadline = time.monotonic() + 10
        while len(got) < n and time.monotonic() < deadline:
            msg = bus.recv(timeout=0.5)
            if msg is not None:
                got.append(msg)
    assert [m.arbitration_id for m in got] == [arb_id] * n
    assert all(m.is_extended_id and m.dlc == 8 for m in got)
    assert [m.data[1] for m in got] == list(range(n))
    assert bytes(got[0].data) == bytes([0xA5, 0, 0, 0, 0, 0, 0x5A, 0xFF])


CANDUMP_LINE = re.compile(r"^\((\d+\.\d+)\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#([0-9A-F]*)$")


def test_candump_captures_python_can_frames():
    """`candump -L -n N vcan0` (can-utils) sees the frames python-can sends."""
    candump = shutil.which("candump")
    if candump is None:
        msg = "candump (can-utils) not installed"
        if os.environ.get("HIL_REQUIRE_VCAN", "").strip() not in ("", "0"):
            pytest.fail(f"HIL_REQUIRE_VCAN=1 but {msg}", pytrace=False)
        pytest.skip(msg)
    n = 5
    dump = subprocess.Popen(
        [candump, "-L", "-n", str(n), f"{VCAN_CHANNEL},7E0:7FF,18DAF100:1FFFFFFF"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # candump may not be listening yet: send a numbered frame every 20 ms until it has n and exits.
    sent = 0
    try:
        with can.Bus(interface="socketcan", channel=VCAN_CHANNEL) as bus:
            deadline = time.monotonic() + 20
            while dump.poll() is None and time.monotonic() < deadline:
                ext = sent % 2 == 1
                bus.send(
                    can.Message(
                        arbitration_id=0x18DAF100 if ext else 0x7E0,
                        is_extended_id=ext,
                        data=bytes([sent & 0xFF, 0x02, 0x01, 0x0C]),
                    )
                )
                sent += 1
                time.sleep(0.02)
        out, err = dump.communicate(timeout=10)
    finally:
        if dump.poll() is None:
            dump.kill()
            dump.communicate()
    assert dump.returncode == 0, f"candump exit {dump.returncode}: {err}"
    lines = out.strip().splitlines()
    assert len(lines) == n, out
    counters = []
    for line in lines:
        m = CANDUMP_LINE.match(line)
        assert m, line
        _, iface, can_id, data = m.groups()
        assert iface == VCAN_CHANNEL
        counter = int(data[:2], 16)
        assert data[2:] == "02010C", line
        assert can_id == ("18DAF100" if counter % 2 else "7E0"), line
        counters.append(counter)
    # consecutive frames, in order, starting wherever candump began listening
    assert counters == list(range(counters[0], counters[0] + n)), counters
    assert sent >= n
