"""Transports are python-can configuration: option/environment/~/.canrc resolution, the resilient bus
wrapper both nodes send through, and the embedded socketcand hub for machines without CAN."""

from .bus import (
    BusConfigError,
    ResilientBus,
    TransportError,
    accept_only,
    add_bus_arguments,
    check_output_file,
    describe,
    hub_config,
    hub_port,
    open_bus,
    resolve_config,
    stop_on_signals,
    vcan_available,
)
from .logfile import FrameLog, check_log_file, open_log

__all__ = [
    "BusConfigError",
    "FrameLog",
    "ResilientBus",
    "TransportError",
    "accept_only",
    "add_bus_arguments",
    "check_log_file",
    "check_output_file",
    "describe",
    "hub_config",
    "hub_port",
    "open_bus",
    "open_log",
    "resolve_config",
    "stop_on_signals",
    "vcan_available",
]
