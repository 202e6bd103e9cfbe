"""A bus that cannot be opened is one line naming the bus, the cause and what to do (exit code 1)."""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import can
import pytest

from transport import TransportError, open_bus

ROOT = Path(__file__).resolve().parents[2]


def _fail_with(monkeypatch, exc: BaseException) -> None:
    def bus(**_: object) -> can.BusABC:
        raise exc

    monkeypatch.setattr(can, "Bus", bus)


def test_socketcan_on_a_kernel_without_can_points_to_the_hub_and_with_vcan(monkeypatch) -> None:
    _fail_with(monkeypatch, OSError(errno.EAFNOSUPPORT, "Address family not supported by protocol"))
    with pytest.raises(TransportError) as err:
        open_bus({"interface": "socketcan", "channel": "can9"})
    assert str(err.value) == (
        "bus: cannot open socketcan can9: this kernel has no SocketCAN (Address family not supported by "
        "protocol); use the embedded hub (no -i/-c, or start `can-hub`) or run the command under "
        ".ci/vcan/with-vcan for a vcan0"
    )


def test_socketcan_on_a_missing_interface_says_how_to_make_a_vcan0(monkeypatch) -> None:
    _fail_with(monkeypatch, OSError(errno.ENODEV, "No such device"))
    hint = r"no such CAN interface here \(No such device\); `ip link` lists them, a virtual one: sudo"
    with pytest.raises(TransportError, match=r"socketcan can9: " + hint):
        open_bus({"interface": "socketcan", "channel": "can9"})


@pytest.mark.parametrize(
    ("interface", "library"),
    [("kvaser", "Kvaser CANlib (libcanlib.so"), ("pcan", "PCAN-Basic (libpcanbasic.so"),
     ("neovi", "python-ics (pip install python-ics)")],
)  # fmt: skip
def test_a_vendor_interface_without_its_library_names_the_library(monkeypatch, interface, library) -> None:
    _fail_with(monkeypatch, ImportError("library not found"))
    with pytest.raises(TransportError) as err:
        open_bus({"interface": interface, "channel": "0"})
    assert str(err.value).startswith(f"bus: cannot open {interface} 0: its driver needs ")
    assert library in str(err.value) and str(err.value).endswith("(ImportError: library not found)")


def test_any_other_failure_keeps_python_can_s_own_text_on_one_line(monkeypatch) -> None:
    _fail_with(monkeypatch, can.CanInitializationError("bad bitrate\n  for this adapter"))
    with pytest.raises(TransportError) as err:
        open_bus({"interface": "slcan", "channel": "/dev/ttyACM0"})
    assert str(err.value) == "bus: cannot open slcan /dev/ttyACM0: bad bitrate | for this adapter"


@pytest.mark.parametrize("bus_args", [["-i", "socketcan", "-c", "can9"], ["-i", "kvaser", "-c", "0"]])
def test_the_controller_reports_an_unopenable_bus_in_one_line_with_exit_code_1(bus_args: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "controller", *bus_args], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(f"error: bus: cannot open {bus_args[1]} {bus_args[3]}: ")
    if bus_args[1] == "kvaser":  # no driver warnings before the line, and the library named in it
        assert "Kvaser CANlib" in lines[0]
