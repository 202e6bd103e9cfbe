"""Bus configuration shared by every process: python-can's own options, and the embedded hub default.

Precedence: command line (``--interface``, ``--channel``, ``--bitrate``, ``--bus-kwargs``) >
environment (``CAN_INTERFACE``, ``CAN_CHANNEL``, ``CAN_BITRATE``) > python-can config files
(``~/.canrc`` ...) > the embedded hub (``socketcand`` on 127.0.0.1:29536, channel ``hil0``).
A transport is configuration only: ``socketcan vcan0``, ``socketcan can0``, a PEAK or Kvaser
adapter and the hub all go through :func:`open_bus` with no other code path.
"""

from __future__ import annotations

import argparse
import logging
import os
import socket
import time
from typing import Any

import can
import can.cli
import can.util

from .hub import DEFAULT_CHANNEL, DEFAULT_HOST, DEFAULT_PORT

#: Environment variable with the hub's port, used when no interface is configured at all.
HUB_PORT_ENV = "HIL_HUB_PORT"


class TransportError(Exception):
    """The bus could not be opened; the text names the configuration and the cause."""


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """python-can's standard bus options (``-i/--interface``, ``-c/--channel``, ``-b/--bitrate``, ...)."""
    can.cli.add_bus_arguments(parser)


def hub_config(port: int | None = None) -> dict[str, Any]:
    """python-can configuration that joins the embedded hub."""
    if port is None:
        port = int(os.environ.get(HUB_PORT_ENV, DEFAULT_PORT))
    return {"interface": "socketcand", "channel": DEFAULT_CHANNEL, "host": DEFAULT_HOST, "port": port}


def resolve_config(namespace: argparse.Namespace | None = None) -> dict[str, Any]:
    """Merge command line, environment and config files into one python-can configuration."""
    given: dict[str, Any] = {}
    if namespace is not None:
        for key in ("interface", "channel", "bitrate", "fd", "data_bitrate", "timing"):
            if key in namespace and getattr(namespace, key) is not None:
                given[key] = getattr(namespace, key)
        given.update(getattr(namespace, "bus_kwargs", {}) or {})
    try:
        config = dict(can.util.load_config(config=given))
    except can.CanInterfaceNotImplementedError:
        if "interface" in given:
            raise
        config = {**hub_config(), **given}
    if config.get("interface") == "socketcand":
        config.setdefault("host", DEFAULT_HOST)
        config.setdefault("port", int(os.environ.get(HUB_PORT_ENV, DEFAULT_PORT)))
        config["channel"] = config.get("channel") or DEFAULT_CHANNEL
    return config


def describe(config: dict[str, Any]) -> str:
    """One-line human description of a bus configuration."""
    text = f"{config.get('interface')} {config.get('channel')}"
    if config.get("interface") == "socketcand":
        text += f" @ {config.get('host')}:{config.get('port')}"
    return text


def open_bus(config: dict[str, Any], *, connect_timeout_s: float = 5.0) -> can.BusABC:
    """Open the bus a configuration describes.

    For ``socketcand`` the server is probed first, so a missing hub fails within
    ``connect_timeout_s`` with a clear message instead of python-can's 10 s retry loop.

    :raises TransportError: the bus cannot be opened.
    """
    config = dict(config)
    if config.get("interface") == "socketcand":
        logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)
        _probe_tcp(config, connect_timeout_s)
        config.setdefault("tcp_tune", True)
    try:
        return can.Bus(**config)
    except Exception as exc:  # python-can raises many types (OSError, CanError, ImportError ...)
        raise TransportError(f"bus: cannot open {describe(config)}: {exc}") from exc


def _probe_tcp(config: dict[str, Any], timeout_s: float) -> None:
    host, port = str(config["host"]), int(config["port"])
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return
        except OSError as exc:
            if time.monotonic() >= deadline:
                raise TransportError(
                    f"bus: cannot open {describe(config)}: no socketcand server ({exc.strerror or exc}); "
                    "start one with `can-hub` or choose another interface"
                ) from exc
            time.sleep(0.05)


def vcan_available(channel: str = "vcan0") -> bool:
    """True when a SocketCAN interface of that name can be opened here."""
    if not hasattr(socket, "AF_CAN"):
        return False
    try:
        bus = can.Bus(interface="socketcan", channel=channel)
    except Exception:
        return False
    bus.shutdown()
    return True
