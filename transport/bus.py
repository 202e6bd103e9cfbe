"""Bus configuration shared by every process: python-can's own options, and the embedded hub default.

Precedence: command line (``--interface``, ``--channel``, ``--bitrate``, ``--bus-kwargs``) >
environment (``CAN_INTERFACE``, ``CAN_CHANNEL``, ``CAN_BITRATE``) > python-can config files
(``~/.canrc`` ...) > the embedded hub (``socketcand`` on 127.0.0.1:29536, channel ``hil0``).
A transport is configuration only: ``socketcan vcan0``, ``socketcan can0``, a PEAK or Kvaser
adapter and the hub all go through :func:`open_bus` with no other code path.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import logging
import os
import signal
import socket
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import can
import can.cli
import can.util
from can.interfaces.socketcand.socketcand import convert_can_message_to_ascii_message

from .hub import DEFAULT_CHANNEL, DEFAULT_HOST, DEFAULT_PORT

#: Environment variable with the hub's port, used when no interface is configured at all.
HUB_PORT_ENV = "HIL_HUB_PORT"
#: How long a timed receive pauses after an interface failed in place, s (no busy loop).
DOWN_PAUSE_S = 0.05


class TransportError(Exception):
    """The bus could not be opened; the text names the configuration and the cause."""


class BusConfigError(ValueError):
    """A bus or output option is malformed (a usage error); the text names the option."""


def hub_port() -> int:
    """The embedded hub's port: ``HIL_HUB_PORT`` or 29536.

    :raises BusConfigError: the variable is not an integer 1..65535.
    """
    raw = os.environ.get(HUB_PORT_ENV)
    if raw is None:
        return DEFAULT_PORT
    try:
        port = int(raw)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        raise BusConfigError(f"{HUB_PORT_ENV}: expected an integer 1..65535, but got {raw!r}")
    return port


def check_output_file(path: str, option: str) -> None:
    """An output file whose directory exists (checked before a run, not after it)."""
    parent = Path(path).parent
    if not parent.is_dir():
        raise BusConfigError(f"{option}: directory {parent} does not exist")


def add_bus_arguments(parser: argparse.ArgumentParser, *, node: bool = False) -> None:
    """python-can's standard bus options (``-i/--interface``, ``-c/--channel``, ``-b/--bitrate``, ...);
    with ``node``, also ``--receive-all`` (no acceptance filter: see :func:`accept_only`)."""
    can.cli.add_bus_arguments(parser)
    if node:
        parser.add_argument(
            "--receive-all", action="store_true",
            help="hear every frame on the bus, not only the DBC's (the default filter keeps foreign "
            "identifiers out, in the kernel on SocketCAN); foreign frames are then counted and logged",
        )  # fmt: skip


def hub_config(port: int | None = None) -> dict[str, Any]:
    """python-can configuration that joins the embedded hub."""
    if port is None:
        port = hub_port()
    return {"interface": "socketcand", "channel": DEFAULT_CHANNEL, "host": DEFAULT_HOST, "port": port}


def resolve_config(namespace: argparse.Namespace | None = None) -> dict[str, Any]:
    """Merge command line, environment and config files into one python-can configuration.

    :raises BusConfigError: an unknown interface, or a bad ``HIL_HUB_PORT``.
    """
    given: dict[str, Any] = {}
    if namespace is not None:
        for key in ("interface", "channel", "bitrate", "fd", "data_bitrate", "timing"):
            if key in namespace and getattr(namespace, key) is not None:
                given[key] = getattr(namespace, key)
        given.update(getattr(namespace, "bus_kwargs", {}) or {})
    try:
        config = dict(can.util.load_config(config=given))
    except can.CanInterfaceNotImplementedError as exc:
        if "interface" in given or 'Unknown interface type "None"' not in str(exc):
            raise BusConfigError(f"bus configuration: {exc}") from None  # named, but unknown
        config = {**hub_config(), **given}  # nothing configured anywhere: the embedded hub
    if config.get("interface") == "socketcand":
        config.setdefault("host", DEFAULT_HOST)
        config.setdefault("port", hub_port())
        config["channel"] = config.get("channel") or DEFAULT_CHANNEL
    return config


def accept_only(
    config: dict[str, Any], filters: list[dict[str, Any]], *, receive_all: bool = False
) -> dict[str, Any]:
    """``config`` with python-can ``can_filters`` set to ``filters`` (the DBC's acceptance filters), unless
    ``receive_all`` or the configuration names its own ``can_filters`` (python-can's then apply)."""
    if receive_all or "can_filters" in config:
        return dict(config)
    return {**config, "can_filters": filters}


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

    :raises TransportError: the bus cannot be opened; one line naming the bus, the cause and, for a
        kernel without CAN or a missing vendor library, what to do (:func:`open_error_text`).
    """
    config = dict(config)
    if config.get("interface") == "socketcand":
        logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)
        _probe_tcp(config, connect_timeout_s)
        config.setdefault("tcp_tune", True)
    with _held_can_logs() as held:
        try:
            bus = can.Bus(**config)
        except Exception as exc:  # python-can raises many types (OSError, CanError, ImportError ...)
            held.clear()  # the interface's import-time warnings: the one line below says it
            raise TransportError(open_error_text(config, exc)) from exc
    return bus


#: Interfaces whose python-can driver needs a vendor library or package: what to install.
VENDOR_LIBRARIES: dict[str, str] = {
    "kvaser": "Kvaser CANlib (libcanlib.so; Kvaser's Linux driver and SDK, linuxcan)",
    "pcan": "PEAK-System's PCAN-Basic (libpcanbasic.so; the PCAN-Basic API for Linux)",
    "vector": "Vector's XL Driver Library (vxlapi64.dll; Windows only)",
    "ixxat": "HMS IXXAT VCI (Windows) or ECI (Linux) driver",
    "etas": "ETAS BOA (Windows only)",
    "neovi": "Intrepid's python-ics (pip install python-ics)",
    "nixnet": "NI-XNET and its Python package (pip install nixnet)",
    "gs_usb": "gs_usb and pyusb (pip install gs-usb)",
    "canalystii": "canalystii (pip install canalystii)",
    "cantact": "cantact (pip install cantact)",
    "serial": "pyserial (pip install pyserial)",
    "seeedstudio": "pyserial (pip install pyserial)",
}


def open_error_text(config: dict[str, Any], exc: BaseException) -> str:
    """One line for a bus that cannot be opened: the bus, the cause and a hint where one is known."""
    where = f"bus: cannot open {describe(config)}"
    cause = " | ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__
    interface = str(config.get("interface"))
    if interface == "socketcan" and isinstance(exc, OSError):
        if exc.errno == errno.EAFNOSUPPORT:
            return (
                f"{where}: this kernel has no SocketCAN ({exc.strerror}); use the embedded hub (no -i/-c, "
                "or start `can-hub`) or run the command under .ci/vcan/with-vcan for a vcan0"
            )
        if exc.errno == errno.ENODEV:
            return (
                f"{where}: no such CAN interface here ({exc.strerror}); `ip link` lists them, a virtual one: "
                "sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0"
            )
    library = VENDOR_LIBRARIES.get(interface)
    missing = (ImportError, NameError, AttributeError, OSError, TypeError)
    missing += (can.CanInterfaceNotImplementedError,)
    if library is not None and isinstance(exc, missing):
        text = f"{where}: its driver needs {library}, missing or unusable here"
        return f"{text} ({type(exc).__name__}: {cause})"
    return f"{where}: {cause}"


@contextlib.contextmanager
def _held_can_logs() -> Iterator[list[logging.LogRecord]]:
    """Hold python-can's log records while a bus opens; pass them on afterwards unless cleared
    (a failed open is one line, not a driver's import warnings followed by a traceback)."""
    held: list[logging.LogRecord] = []

    class _Hold(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            held.append(record)

    root = logging.getLogger("can")
    handler, propagate = _Hold(), root.propagate
    root.addHandler(handler)
    root.propagate = False
    try:
        yield held
    finally:
        root.removeHandler(handler)
        root.propagate = propagate
        for record in held:
            root.handle(record)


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


def stop_on_signals() -> threading.Event:
    """An event that SIGINT and SIGTERM set: a node's loop checks it and stops cleanly (logs flushed)."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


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


def can_carry(msg: can.Message) -> bool:
    """Whether a CAN bus can carry this frame: an 11-bit id 0..0x7FF or a 29-bit id 0..0x1FFFFFFF,
    at most 8 data bytes (64 for CAN FD). Anything else (a negative id parsed from a malformed
    socketcand line, say) is no frame, and no logger or decoder is asked to take it."""
    limit = 0x1FFFFFFF if msg.is_extended_id else 0x7FF
    max_len = 64 if msg.is_fd else 8
    return 0 <= msg.arbitration_id <= limit and 0 <= msg.dlc <= max_len and len(msg.data) <= max_len


def _stream_socket(bus: can.BusABC) -> socket.socket | None:
    """The TCP socket under a socketcand client (python-can keeps it private and reports the end of
    the stream as an empty receive, i.e. ``None``, instead of raising)."""
    for value in vars(bus).values():
        if isinstance(value, socket.socket) and value.type == socket.SOCK_STREAM:
            return value
    return None


def _stream_ended(sock: socket.socket) -> bool:
    """True when the peer closed or reset the connection (peeked: nothing is consumed)."""
    try:
        return sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
    except (BlockingIOError, InterruptedError):
        return False
    except OSError:
        return True


class ResilientBus:
    """A bus that survives its interface going down and coming back.

    ``send``, ``send_many`` and ``recv`` never raise for transport faults: a failed send is counted
    and the frame dropped (as a CAN controller in bus-off drops it); a broken connection (an error, or for
    socketcand the end of the TCP stream, which python-can's client reports as "no frame") is
    re-opened after ``retry_s`` seconds, the wait doubling up to ``max_retry_s`` while it stays down
    and reset once it is back. Waits are never spun on. Counters: :attr:`send_errors`,
    :attr:`recv_errors`, :attr:`reopens`, :attr:`frames_malformed` (received frames no CAN bus can
    carry, dropped: see :func:`can_carry`).

    :param config: python-can configuration (see :func:`resolve_config`).
    :param clock: monotonic clock in seconds (injected for tests).
    """

    def __init__(
        self,
        config: dict[str, Any],
        *,
        retry_s: float = 0.05,
        max_retry_s: float = 0.2,
        clock: Any = time.monotonic,
    ) -> None:
        self.config = dict(config)
        self.retry_s = retry_s
        self.max_retry_s = max_retry_s
        self._clock = clock
        self.send_errors = 0
        self.recv_errors = 0
        self.reopens = 0
        self.frames_malformed = 0
        self.last_error = ""
        self._backoff_s = retry_s
        self._bus: can.BusABC | None = None
        self._stream: socket.socket | None = None
        self._write_text: Any = None  #: socketcand: python-can's own text writer (see send_many)
        self._attach(open_bus(self.config))
        self._next_try = 0.0

    @property
    def is_open(self) -> bool:
        return self._bus is not None

    def _attach(self, bus: can.BusABC) -> None:
        self._bus = bus
        socketcand = self.config.get("interface") == "socketcand"
        self._stream = _stream_socket(bus) if socketcand else None
        self._write_text = getattr(bus, "_tcp_send", None) if socketcand else None

    def _open(self) -> can.BusABC:
        """One attempt to open the bus (no waiting: the caller's schedule goes on)."""
        return open_bus(self.config, connect_timeout_s=0.0)

    def _fail(self, exc: BaseException) -> None:
        self.last_error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if self.config.get("interface") == "socketcand" and self._bus is not None:
            # a TCP connection does not heal itself: drop it and reconnect later
            try:
                self._bus.shutdown()
            except Exception:  # noqa: BLE001 - already broken
                pass
            self._bus = None
            self._stream = None
            self._write_text = None
            self._next_try = self._clock() + self._backoff_s

    def _ensure(self) -> can.BusABC | None:
        if self._bus is None and self._clock() >= self._next_try:
            try:
                self._attach(self._open())
                self.reopens += 1
                self._backoff_s = self.retry_s
            except TransportError as exc:
                self.last_error = str(exc)
                self._backoff_s = min(self.max_retry_s, 2.0 * self._backoff_s)
                self._next_try = self._clock() + self._backoff_s
        return self._bus

    def _wait_down(self, timeout: float | None) -> None:
        """While the transport is down, a blocking or timed receive waits (until the next attempt
        at most) instead of returning at once into a busy loop."""
        if timeout is None or timeout > 0:
            if self._bus is None:  # closed: until the next attempt to reopen it
                pause = max(0.001, self._next_try - self._clock())
            else:  # an interface that fails in place (socketcan while the link is down)
                pause = DOWN_PAUSE_S
            time.sleep(pause if timeout is None else min(timeout, pause))

    def send(self, msg: can.Message) -> bool:
        """Send a frame; ``False`` (and counted) when the transport refused it."""
        bus = self._ensure()
        if bus is None:
            self.send_errors += 1
            return False
        try:
            bus.send(msg)
            return True
        except (can.CanError, OSError) as exc:
            self.send_errors += 1
            self._fail(exc)
            return False

    def send_many(self, msgs: Sequence[can.Message]) -> list[bool]:
        """Send frames in order; per frame whether the transport took it, as :meth:`send` says.

        On ``socketcand`` the frames go out in one write: python-can's own command text per frame
        (``convert_can_message_to_ascii_message``, what its ``send`` writes), joined and written by
        its own writer (one ``sendall``), so the server reads one burst instead of one per frame.
        That write is all or nothing: when it fails, every frame of it counts as a failed send (as
        per-frame sends would, each refused once the broken connection is dropped) and the
        connection is re-opened later, as after a failed :meth:`send`. Every other interface gets
        one :meth:`send` per frame (python-can offers no batch write for them).
        """
        write = self._write_text
        if write is None or len(msgs) < 2:  # down (send counts and re-opens), or nothing to join
            return [self.send(msg) for msg in msgs]
        try:
            write("".join(map(convert_can_message_to_ascii_message, msgs)))
        except (can.CanError, OSError) as exc:
            self.send_errors += len(msgs)
            self._fail(exc)
            return [False] * len(msgs)
        return [True] * len(msgs)

    def recv(self, timeout: float | None) -> can.Message | None:
        """Receive one frame or ``None`` after ``timeout`` seconds (also while the transport is down)."""
        bus = self._ensure()
        if bus is None:
            self._wait_down(timeout)
            return None
        try:
            msg = bus.recv(timeout)
        except (can.CanError, OSError) as exc:
            self.recv_errors += 1
            self._fail(exc)
            self._wait_down(timeout)
            return None
        if msg is None:
            if self._stream is not None and _stream_ended(self._stream):
                self.recv_errors += 1
                self._fail(EOFError(f"end of stream from {describe(self.config)}"))
                self._wait_down(timeout)
            return None
        if not can_carry(msg):
            self.frames_malformed += 1
            return None
        return msg

    def shutdown(self) -> None:
        """Close the bus (idempotent)."""
        if self._bus is not None:
            try:
                self._bus.shutdown()
            finally:
                self._bus = None
                self._stream = None
                self._write_text = None

    def __enter__(self) -> ResilientBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()
