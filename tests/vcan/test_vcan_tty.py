"""Interactive bus tools on vcan0 where the suite runs (natively or inside .ci/vcan/with-vcan's guest):
pseudo-terminals exist (devpts), python-can's ``can.viewer`` and ``cantools monitor`` draw their screens
on one while frames arrive, and ``HIL_VCAN_TTY=1`` gives the command itself a terminal."""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

from dbc import Codec

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "dbc" / "maxxforce13.dbc"
COMBUSTION = dict(Cylinder=1, Cycle=0, CA50=8.0, SOI=-5.0, CA50Valid=1, SoiSource=0)


def _send_frames(stop: threading.Event) -> None:
    codec = Codec.default()
    with can.Bus(interface="socketcan", channel="vcan0") as bus:
        while not stop.is_set():
            bus.send(codec.encode("COMBUSTION", COMBUSTION))
            time.sleep(0.02)


def _screen_of(argv: list[str], wanted: bytes, timeout_s: float = 60.0) -> bytes:
    """Run ``argv`` on a fresh pseudo-terminal while COMBUSTION frames go out on vcan0; return what it
    drew once ``wanted`` appeared (or at the timeout), after quitting it with ``q``."""
    master, slave = pty.openpty()
    env = {**os.environ, "TERM": "xterm", "LINES": "40", "COLUMNS": "120"}
    proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, env=env, cwd=ROOT,
                            start_new_session=True)  # fmt: skip
    os.close(slave)
    stop = threading.Event()
    sender = threading.Thread(target=_send_frames, args=(stop,), daemon=True)
    sender.start()
    screen = b""
    deadline = time.monotonic() + timeout_s
    try:
        while wanted not in screen and time.monotonic() < deadline and proc.poll() is None:
            if select.select([master], [], [], 0.5)[0]:
                try:
                    screen += os.read(master, 65536)
                except OSError:  # the program closed the terminal
                    break
        os.write(master, b"q")
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    finally:
        stop.set()
        sender.join(timeout=5)
        os.close(master)
    return screen


def test_a_pseudo_terminal_can_be_opened() -> None:
    master, slave = pty.openpty()
    try:
        assert os.ttyname(slave).startswith("/dev/pts/")
    finally:
        os.close(master)
        os.close(slave)


def test_python_can_viewer_shows_frames_from_vcan0_on_a_terminal() -> None:
    screen = _screen_of([sys.executable, "-m", "can.viewer", "-i", "socketcan", "-c", "vcan0"], b"0CFF2000")
    assert b"0CFF2000" in screen, screen[-2000:]


def test_cantools_monitor_decodes_frames_from_vcan0_on_a_terminal() -> None:
    monitor = [sys.executable, "-m", "cantools", "monitor", "-i", "socketcan", "-c", "vcan0", str(DBC)]
    screen = _screen_of(monitor, b"COMBUSTION")
    assert b"COMBUSTION" in screen, screen[-2000:]


@pytest.mark.skipif(
    os.environ.get("HIL_VCAN_TTY") != "1", reason="only under HIL_VCAN_TTY=1 .ci/vcan/with-vcan"
)
def test_with_vcan_gives_the_command_a_pseudo_terminal_when_asked() -> None:
    # pytest has put its own files on fds 0-2; the controlling terminal is what the command was given
    fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
    tty_nr = int(fields[4])
    assert 136 <= (tty_nr >> 8) & 0xFFF <= 143  # a UNIX 98 pseudo-terminal slave, /dev/pts/N
