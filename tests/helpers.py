"""Helpers for tests that run the nodes as real processes."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


def spawn(module: str, args: list[str], *, capture_stdout: bool = False) -> subprocess.Popen:
    """``python -m MODULE ARGS`` from the repository root, stderr piped (text), unbuffered."""
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        cwd=REPO,
        env=ENV,
        stdout=subprocess.PIPE if capture_stdout else subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_line(
    proc: subprocess.Popen, prefix: str, timeout_s: float = 60.0, *, drain: bool = False
) -> str:
    """Read ``proc``'s stderr until a line starts with ``prefix``; return it.

    :param drain: keep reading the rest of stderr in a background thread (a process that writes
        more than a pipe holds must not block), for processes whose output is not read later.
    :raises AssertionError: the process ended or ``timeout_s`` passed first.
    """
    deadline = time.monotonic() + timeout_s
    assert proc.stderr is not None
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        if line.startswith(prefix):
            if drain:
                threading.Thread(target=proc.stderr.read, daemon=True).start()
            return line
    raise AssertionError(f"no line starting with {prefix!r} from {proc.args}")


def combustion_rows(log: str | Path) -> list[tuple[int, int, float, float]]:
    """(cylinder, cycle, CA50 CAD, applied SOI CAD) of every COMBUSTION frame in a bus log, in order."""
    import can

    from dbc import Codec

    codec = Codec.default()
    rows = []
    with can.LogReader(str(log)) as reader:
        for msg in reader:
            if codec.name_of(msg.arbitration_id) == "COMBUSTION":
                s = codec.decode(msg).signals
                rows.append((int(s["Cylinder"]), int(s["Cycle"]), float(s["CA50"]), float(s["SOI"])))
    return rows
