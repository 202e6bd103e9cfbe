"""An embedded CAN hub: a minimal socketcand (rawmode) server on loopback that fans frames out.

For machines without a kernel CAN stack. Nodes join it with python-can's built-in ``socketcand``
interface (``interface=socketcand, channel=hil0, host=127.0.0.1, port=29536``), so the same nodes
run unchanged on ``socketcan vcan0`` or a real adapter. Every frame a client sends is delivered to
every *other* client that opened the same channel, like a CAN bus (the sender gets no echo). What one
read of a client brings (a lockstep node's burst) goes out in one write per receiver, in order.

Protocol subset (socketcand rawmode): server ``< hi >``; client ``< open CH >`` -> ``< ok >``;
client ``< rawmode >`` -> ``< ok >``; client ``< send ID DLC B0 .. Bn >``; server to the others
``< frame ID SECS.USECS HEXDATA >``. The hub binds to 127.0.0.1 only.

Run it on its own with ``can-hub`` (or ``python -m transport.hub``), or embed it with :class:`Hub`.
"""

from __future__ import annotations

import argparse
import errno
import ipaddress
import os
import selectors
import socket
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 29536
DEFAULT_CHANNEL = "hil0"
#: A client that stops reading is dropped once this much is queued for it (bytes, ~40k frames).
MAX_OUTBUF = 2 << 20
#: Longest command accepted without its closing '>' (bytes); longer input is discarded.
MAX_COMMAND = 256
#: accept() errors that mean "out of descriptors or memory": the pending connection is refused.
_RESOURCE_ERRNOS = frozenset({errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM})
#: How long the hub stops accepting when it cannot even refuse a connection (s).
ACCEPT_PAUSE_S = 0.1
_HEX_DIGITS = b"0123456789abcdefABCDEF"
_QUICKACK: int | None = getattr(socket, "TCP_QUICKACK", None)  #: Linux only


#: After its ``rawmode`` reply a client gets no frame for this long (s), unless it sends a command
#: first: python-can's client reads that reply with one ``recv`` and fails on anything after it.
#: Frames are held, not dropped; a node sends at once and is released at once, so only a pure
#: listener (candump-like) sees its first frames this much later. 50 ms lost the race on a loaded
#: 2-core machine (1 of 1,800 host tests), 0.5 s covers a descheduled client.
JOIN_SETTLE_S = 0.5


@dataclass
class _Client:
    sock: socket.socket
    state: str = "open"  # open -> rawmode -> raw
    channel: str = ""
    inbuf: bytearray = field(default_factory=bytearray)
    outbuf: bytearray = field(default_factory=bytearray)
    held: bytearray = field(default_factory=bytearray)  #: frames for it while it settles in
    settle_until: float = 0.0  #: monotonic time until which frames for it are held (0: none held)
    writing: bool = False  #: registered for EVENT_WRITE (output waits for the socket)


class Hub:
    """socketcand-compatible fan-out server on loopback.

    :param port: TCP port; 0 picks a free one (see :attr:`port` after :meth:`start`).
    :param host: must be a loopback address.
    :raises ValueError: for a non-loopback ``host``.
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST) -> None:
        if not ipaddress.ip_address(host).is_loopback:
            raise ValueError(f"hub host: expected a loopback address (127.0.0.0/8 or ::1), but got {host}")
        self._host = host
        self._requested_port = port
        self._selector = selectors.DefaultSelector()
        self._clients: dict[socket.socket, _Client] = {}
        self._departed: list[_Client] = []  #: dropped clients whose last commands are still to handle
        self._server: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wake_r, self._wake_w = socket.socketpair()
        self._spare_fd: int | None = None  #: a descriptor held back to refuse connections when out of them
        self._accept_paused_until = 0.0
        self._settling: dict[socket.socket, float] = {}  #: clients whose frames are held, until when
        self._batch: dict[socket.socket, _Client] | None = None  #: clients to write to after a read
        self.frames_forwarded = 0
        self.connections_refused = 0  #: connections closed at once for want of descriptors
        self.client_errors = 0  #: per-client socket errors survived (the client was dropped)
        self.port = port

    # -- life cycle ------------------------------------------------------------------------------
    def start(self) -> Hub:
        """Bind, listen and serve in a background thread; returns self."""
        self.bind()
        self._thread = threading.Thread(target=self.serve_forever, name="can-hub", daemon=True)
        self._thread.start()
        return self

    def bind(self) -> None:
        family = socket.AF_INET6 if ":" in self._host else socket.AF_INET
        server = socket.socket(family, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            server.bind((self._host, self._requested_port))
        except OSError as exc:
            server.close()
            raise OSError(
                f"hub: cannot listen on {self._host}:{self._requested_port}: {exc.strerror}"
            ) from exc
        server.listen(16)
        server.setblocking(False)
        self._server = server
        self.port = server.getsockname()[1]
        self._selector.register(server, selectors.EVENT_READ, "accept")
        self._selector.register(self._wake_r, selectors.EVENT_READ, "wake")
        self._reserve_fd()

    def _reserve_fd(self) -> None:
        if self._spare_fd is None:
            try:
                self._spare_fd = os.open(os.devnull, os.O_RDONLY)
            except OSError:
                self._spare_fd = None

    def stop(self) -> None:
        """Stop serving and close every socket (idempotent)."""
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
            self._thread = None

    def __enter__(self) -> Hub:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- the loop ------------------------------------------------------------------------------
    def serve_forever(self) -> None:
        try:
            while not self._stop.is_set():
                self._resume_accepting()
                self._release_settled()
                for key, events in self._selector.select(timeout=self._select_timeout()):
                    if key.data == "accept":
                        self._accept()
                    elif key.data == "wake":
                        self._wake_r.recv(64)
                    else:
                        client = self._clients.get(key.fileobj)  # type: ignore[arg-type]
                        if client is None:
                            continue
                        try:
                            if events & selectors.EVENT_READ:
                                self._read(client)
                            if events & selectors.EVENT_WRITE and client.sock in self._clients:
                                self._flush(client)
                        except OSError:  # whatever one client's socket does, the others keep their bus
                            self.client_errors += 1
                            self._drop(client)
                    self._handle_departed()
        finally:
            self._close_all()

    def _close_all(self) -> None:
        for client in list(self._clients.values()):
            self._drop(client, deliver_pending=False)
        if self._server is not None:
            try:
                self._selector.unregister(self._server)
            except (KeyError, ValueError):
                pass
            self._server.close()
            self._server = None
        self._selector.close()
        self._wake_r.close()
        self._wake_w.close()
        if self._spare_fd is not None:
            os.close(self._spare_fd)
            self._spare_fd = None

    def _select_timeout(self) -> float:
        now = time.monotonic()
        wake = [t for t in (self._accept_paused_until, *self._settling.values()) if t]
        return max(0.0, min([0.5, *(t - now for t in wake)]))

    def _release_settled(self) -> None:
        """Frames held for clients that have settled in go out now (in order, nothing dropped)."""
        now = time.monotonic()
        for sock in [s for s, t in self._settling.items() if t <= now]:
            client = self._clients.get(sock)
            self._release(client) if client is not None else self._settling.pop(sock, None)

    def _release(self, client: _Client) -> None:
        if self._batch is not None and self._batch.pop(client.sock, None) is not None:
            self._flush(client)  # its answers so far go out first (as without the batch)
        if client.outbuf:  # the rawmode reply has not gone out whole yet: wait for it
            client.settle_until = self._settling[client.sock] = time.monotonic() + 0.001
            return
        self._settling.pop(client.sock, None)
        client.settle_until = 0.0
        held, client.held = client.held, bytearray()
        if held:
            self._queue(client, bytes(held))

    def _accept(self) -> None:
        assert self._server is not None
        try:
            sock, _ = self._server.accept()
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            if exc.errno in _RESOURCE_ERRNOS:
                self._refuse_one()
            return  # ECONNABORTED and the like: that connection is gone, the hub is not
        try:
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _Client(sock)
            self._selector.register(sock, selectors.EVENT_READ, "client")
        except (OSError, ValueError):  # reset before it was set up, or no memory for the selector
            self.client_errors += 1
            sock.close()
            return
        self._clients[sock] = client
        self._queue(client, b"< hi >")

    def _refuse_one(self) -> None:
        """Out of descriptors: free the spare one, accept the pending connection and close it at once
        (the client sees the end of the stream, not a hang), then take the spare back. Without a
        spare, stop accepting for :data:`ACCEPT_PAUSE_S` so the loop does not spin on it."""
        assert self._server is not None
        if self._spare_fd is not None:
            os.close(self._spare_fd)
            self._spare_fd = None
            try:
                sock, _ = self._server.accept()
                sock.close()
                self.connections_refused += 1
            except OSError:
                pass
            self._reserve_fd()
        if self._spare_fd is None:
            self._pause_accepting()

    def _pause_accepting(self) -> None:
        assert self._server is not None
        try:
            self._selector.unregister(self._server)
        except (KeyError, ValueError):
            return
        self._accept_paused_until = time.monotonic() + ACCEPT_PAUSE_S

    def _resume_accepting(self) -> None:
        if self._accept_paused_until and time.monotonic() >= self._accept_paused_until:
            self._accept_paused_until = 0.0
            self._reserve_fd()
            if self._server is not None:
                self._selector.register(self._server, selectors.EVENT_READ, "accept")

    def _drop(self, client: _Client, *, deliver_pending: bool = True) -> None:
        """Close a client. What it sent before it went is still delivered (``deliver_pending``): a
        frame on a bus is not taken back when its sender leaves. (A client that closes its socket
        with frames of ours unread resets the connection: the next write to it fails while its last
        commands still wait, unread, in our receive buffer.) They are handled by
        :meth:`_handle_departed` once the current event is done, so that every client sees frames
        in the same order."""
        if self._clients.pop(client.sock, None) is None:
            return  # dropped already
        self._settling.pop(client.sock, None)
        try:
            self._selector.unregister(client.sock)
        except (KeyError, ValueError):
            pass
        if deliver_pending:
            self._read_pending(client)
            if client.inbuf:
                self._departed.append(client)
        client.sock.close()

    @staticmethod
    def _read_pending(client: _Client) -> None:
        """Take what a departing client's socket still holds (at most :data:`MAX_OUTBUF` bytes)."""
        while len(client.inbuf) < MAX_OUTBUF:
            try:
                data = client.sock.recv(65536)
            except OSError:  # BlockingIOError: nothing more
                return
            if not data:
                return
            client.inbuf += data

    def _handle_departed(self) -> None:
        while self._departed:
            self._commands_batched(self._departed.pop(0))

    def _read(self, client: _Client) -> None:
        try:
            data = client.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if data and _QUICKACK is not None:
            # Acknowledge at once, not after the delayed-ACK timer (up to 40 ms): a client without
            # TCP_NODELAY (python-can's default, e.g. ``can.player``) holds its next frames back
            # until then (Nagle), and if it closes meanwhile with frames of ours unread, its kernel
            # resets the connection and discards those frames before they reach us.
            try:
                client.sock.setsockopt(socket.IPPROTO_TCP, _QUICKACK, 1)
            except OSError:
                pass
        if not data:
            self._drop(client)
            return
        client.inbuf += data
        self._commands_batched(client)

    def _commands_batched(self, client: _Client) -> None:
        """Handle the client's commands, then write once to each client with output: the frames and
        answers of one read go out in one ``send`` per client, in order (not one per frame)."""
        self._batch = {}
        try:
            self._commands(client)
        finally:
            batch, self._batch = self._batch, None
            for receiver in batch.values():
                if receiver.sock in self._clients:
                    self._flush(receiver)

    def _commands(self, client: _Client) -> None:
        """Handle every complete command in the client's input buffer."""
        while True:
            start = client.inbuf.find(b"<")
            end = client.inbuf.find(b">", start + 1) if start >= 0 else -1
            if start < 0 or end < 0:
                if start < 0 or len(client.inbuf) - start > MAX_COMMAND:
                    client.inbuf.clear()
                break
            command = bytes(client.inbuf[start + 1 : end]).split()
            del client.inbuf[: end + 1]
            self._handle(client, command)

    def _handle(self, client: _Client, command: list[bytes]) -> None:
        if not command:
            return
        verb = command[0]
        if client.state == "open" and verb == b"open" and len(command) == 2:
            client.channel = command[1].decode("ascii", "replace")
            client.state = "rawmode"
            self._queue(client, b"< ok >")
        elif client.state == "rawmode" and verb == b"rawmode":
            client.state = "raw"
            self._queue(client, b"< ok >")
            client.settle_until = self._settling[client.sock] = time.monotonic() + JOIN_SETTLE_S
        elif client.state == "raw" and verb == b"send" and len(command) >= 3:
            if client.settle_until:  # it has read its reply: it sends only once it has
                self._release(client)
            self._forward(client, command)
        else:
            self._queue(client, b"< error unexpected command >")

    def _forward(self, sender: _Client, command: list[bytes]) -> None:
        frame_fields = parse_send(command)
        if frame_fields is None:
            self._queue(sender, b"< error bad frame >")
            return
        can_id, data = frame_fields
        payload = data.hex().upper().encode("ascii")
        now = time.time()
        frame = b"< frame %s %d.%06d %s >" % (can_id.upper(), int(now), int((now % 1) * 1e6), payload)
        self.frames_forwarded += 1
        for client in list(self._clients.values()):
            if client is not sender and client.state == "raw" and client.channel == sender.channel:
                if client.settle_until:
                    if len(client.held) + len(frame) > MAX_OUTBUF:
                        self._drop(client)
                    else:
                        client.held += frame
                else:
                    self._queue(client, frame)

    def _queue(self, client: _Client, data: bytes) -> None:
        if client.sock not in self._clients:
            return  # dropped (its pending commands may still be handled): no answers
        flushing = bool(client.outbuf)
        if len(client.outbuf) + len(data) > MAX_OUTBUF:
            self._drop(client)  # it stopped reading: a bus would not wait for it either
            return
        client.outbuf += data
        if not flushing:  # else it waits already: for the socket (EVENT_WRITE) or the batch's end
            if self._batch is None:
                self._flush(client)
            else:
                self._batch[client.sock] = client

    def _flush(self, client: _Client) -> None:
        try:
            sent = client.sock.send(client.outbuf)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            self._drop(client)
            return
        del client.outbuf[:sent]
        if bool(client.outbuf) == client.writing:
            return  # registered as it should be: no system call
        client.writing = bool(client.outbuf)
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if client.writing else 0)
        try:
            self._selector.modify(client.sock, events, "client")
        except (KeyError, ValueError):
            pass
        except OSError:  # e.g. no memory for the selector: this client goes, not the hub
            self.client_errors += 1
            self._drop(client)


def _hex(token: bytes, digits: tuple[int, ...], maximum: int) -> int | None:
    """A token of exactly ``digits`` hex digits (no sign, prefix or underscore) worth at most ``maximum``."""
    if len(token) not in digits or token.strip(_HEX_DIGITS):
        return None
    value = int(token, 16)
    return value if value <= maximum else None


def parse_send(command: list[bytes]) -> tuple[bytes, bytes] | None:
    """``send ID DLC B0 .. Bn`` -> (ID as sent, payload), or ``None`` when it is not a frame a CAN bus
    carries: ID 3 hex digits <= 0x7FF (11-bit) or 8 hex digits <= 0x1FFFFFFF (29-bit), DLC one hex
    digit 0..8, exactly DLC data bytes of one or two hex digits each (python-can sends ``f"{x:x}"``)."""
    if len(command) < 3 or command[0] != b"send":
        return None
    can_id = command[1]
    limit = 0x7FF if len(can_id) == 3 else 0x1FFFFFFF
    if _hex(can_id, (3, 8), limit) is None:
        return None
    dlc = _hex(command[2], (1,), 8)
    if dlc is None or len(command) - 3 != dlc:
        return None
    pairs = [t if len(t) == 2 else b"0" + t if len(t) == 1 else b"?" for t in command[3:]]
    try:  # one C call checks and converts every byte (tokens hold no whitespace: split() took it)
        return can_id, bytes.fromhex(b"".join(pairs).decode("ascii"))
    except ValueError:  # a sign, prefix, underscore, non-ASCII digit or a token of 3+ digits
        return None


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"expected a TCP port 0..65535, but got {text!r}")
    return port


def main(argv: Sequence[str] | None = None) -> int:
    """``can-hub``: serve the embedded hub until interrupted."""
    parser = argparse.ArgumentParser(prog="can-hub", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--port", type=_port, default=None, help=f"TCP port (default: $HIL_HUB_PORT or {DEFAULT_PORT})"
    )
    parser.add_argument("--host", default=DEFAULT_HOST, help="loopback address to bind (default 127.0.0.1)")
    args = parser.parse_args(argv)
    if args.port is None:
        raw = os.environ.get("HIL_HUB_PORT", str(DEFAULT_PORT))
        try:
            args.port = _port(raw)
        except argparse.ArgumentTypeError as exc:
            sys.stderr.write(f"error: HIL_HUB_PORT: {exc}\n")
            return 2
    try:
        hub = Hub(args.port, args.host)
        hub.bind()
    except (ValueError, OSError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2 if isinstance(exc, ValueError) else 1
    sys.stderr.write(
        f"can-hub: serving socketcand rawmode on {args.host}:{hub.port}; join with "
        f"--interface socketcand --channel {DEFAULT_CHANNEL} --bus-kwargs host={args.host} port={hub.port}\n"
    )
    try:
        hub.serve_forever()
    except KeyboardInterrupt:
        pass
    sys.stderr.write(f"can-hub: stopped after forwarding {hub.frames_forwarded} frames\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
