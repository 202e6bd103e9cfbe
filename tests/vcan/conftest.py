"""Shared logic for the tests that need a real SocketCAN ``vcan0`` (``@pytest.mark.vcan``).

* Every test collected from this directory gets the ``vcan`` marker automatically, so
  ``pytest -m vcan`` selects them and ``pytest -m "not vcan"`` leaves them out.
* Before a ``vcan`` test in this directory runs, we try once per session to open
  ``can.Bus(interface="socketcan", channel="vcan0")``.  If that fails the test is
  **skipped** -- unless the environment has ``HIL_REQUIRE_VCAN=1`` (as set by CI when it
  runs the suite under ``.ci/vcan/with-vcan``), in which case the test **fails**.
* Tests may also request the ``vcan_bus_available`` fixture: it returns the channel name
  (``"vcan0"``) and applies the same skip/fail rule.

Nothing here imports the project packages.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

VCAN_CHANNEL = "vcan0"
_HERE = Path(__file__).parent.resolve()


def vcan_required() -> bool:
    """True when CI demands the vcan tests run (``HIL_REQUIRE_VCAN=1``)."""
    return os.environ.get("HIL_REQUIRE_VCAN", "").strip() not in ("", "0")


@functools.cache
def vcan_unavailable_reason() -> str | None:
    """None if a socketcan bus on vcan0 can be opened, else why not (probed once)."""
    try:
        import can
    except ImportError as exc:  # pragma: no cover - python-can is a dependency
        return f"python-can not importable: {exc}"
    try:
        bus = can.Bus(interface="socketcan", channel=VCAN_CHANNEL)
    except Exception as exc:  # noqa: BLE001 - any failure means "no vcan0"
        return f"cannot open socketcan {VCAN_CHANNEL}: {type(exc).__name__}: {exc}"
    bus.shutdown()
    return None


def require_vcan() -> str:
    """Skip (or fail, with HIL_REQUIRE_VCAN=1) unless vcan0 is usable; return the channel."""
    reason = vcan_unavailable_reason()
    if reason is not None:
        if vcan_required():
            pytest.fail(f"HIL_REQUIRE_VCAN=1 but {reason}", pytrace=False)
        pytest.skip(f"{reason} (run under .ci/vcan/with-vcan)")
    return VCAN_CHANNEL


def pytest_collection_modifyitems(config, items):
    for item in items:
        if _HERE in Path(str(item.path)).resolve().parents:
            item.add_marker(pytest.mark.vcan)


def pytest_runtest_setup(item):
    if item.get_closest_marker("vcan") is not None:
        require_vcan()


@pytest.fixture
def vcan_bus_available() -> str:
    """The vcan channel name; skips/fails like the marker if vcan0 cannot be opened."""
    return require_vcan()
