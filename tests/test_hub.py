"""The embedded hub is a socketcand rawmode server on loopback that behaves like a bus."""

from __future__ import annotations

import can
import pytest

from tests.helpers import join_stepped
from transport import TransportError, open_bus
from transport.hub import Hub


def test_frame_from_one_client_reaches_every_other_client(hub_config: dict) -> None:
    with open_bus(hub_config) as a, open_bus(hub_config) as b, open_bus(hub_config) as c:
        a.send(can.Message(arbitration_id=0x0CF00400, data=bytes([1, 2, 3, 4, 0xE0, 0x15, 7, 8])))
        for rx in (b, c):
            msg = rx.recv(2.0)
            assert msg is not None and msg.arbitration_id == 0x0CF00400 and msg.is_extended_id
            assert bytes(msg.data) == bytes([1, 2, 3, 4, 0xE0, 0x15, 7, 8])


def test_sender_gets_no_echo(hub_config: dict) -> None:
    with open_bus(hub_config) as a, open_bus(hub_config) as b:
        a.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01"))
        assert b.recv(2.0) is not None
        assert a.recv(0.2) is None


def test_standard_ids_and_short_frames_keep_their_format(hub_config: dict) -> None:
    with open_bus(hub_config) as a, open_bus(hub_config) as b:
        a.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\xaa\x0b"))
        msg = b.recv(2.0)
        assert (msg.arbitration_id, msg.is_extended_id, bytes(msg.data)) == (0x7FF, False, b"\xaa\x0b")


def test_channels_are_separate_buses(hub_config: dict) -> None:
    other = {**hub_config, "channel": "hil1"}
    with open_bus(hub_config) as a, open_bus(other) as b:
        a.send(can.Message(arbitration_id=0x10, is_extended_id=False, data=b""))
        assert b.recv(0.2) is None


def test_burst_of_2000_frames_arrives_complete_and_in_order(hub_config: dict) -> None:
    with open_bus(hub_config) as a, open_bus(hub_config) as b:
        for i in range(2000):
            a.send(can.Message(arbitration_id=0x18FF1000, data=i.to_bytes(2, "little") + bytes(6)))
        got = []
        while len(got) < 2000:
            msg = b.recv(2.0)
            assert msg is not None, f"lost after {len(got)} frames"
            got.append(int.from_bytes(msg.data[:2], "little"))
        assert got == list(range(2000))


def test_hub_refuses_a_non_loopback_address() -> None:
    with pytest.raises(ValueError, match="expected a loopback address"):
        Hub(port=0, host="0.0.0.0")


def test_missing_hub_is_a_clear_transport_error() -> None:
    with Hub(port=0) as hub:
        port = hub.port
    config = {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": port}
    with pytest.raises(
        TransportError, match=r"bus: cannot open socketcand hil0 @ 127.0.0.1:\d+: no socketcand server"
    ):
        open_bus(config, connect_timeout_s=0.3)


def test_malformed_send_commands_are_answered_with_an_error_and_not_forwarded(hub, hub_config: dict) -> None:
    import socket

    with open_bus(hub_config) as listener, socket.create_connection(("127.0.0.1", hub.port)) as raw:
        raw.recv(64)  # < hi >
        raw.sendall(b"< open hil0 >")
        raw.recv(64)
        raw.sendall(b"< rawmode >")
        raw.recv(64)
        for bad in (
            b"< send 123 9 1 2 3 4 5 6 7 8 9 >",
            b"< send 123 2 01 >",
            b"< send 12345 1 01 >",
            b"< send xyz 1 01 >",
        ):
            raw.sendall(bad)
            assert b"error" in raw.recv(64)
        raw.sendall(b"< send 123 1 AB >")
        msg = listener.recv(2.0)
        assert msg is not None and bytes(msg.data) == b"\xab"
        assert listener.recv(0.2) is None


def test_an_unknown_interface_in_the_environment_is_a_configuration_error(monkeypatch) -> None:
    from transport import BusConfigError, resolve_config

    monkeypatch.setenv("CAN_INTERFACE", "nosuch")
    with pytest.raises(BusConfigError, match='bus configuration: Unknown interface type "nosuch"'):
        resolve_config(None)


def test_with_nothing_configured_the_nodes_join_the_embedded_hub(monkeypatch, tmp_path) -> None:
    from transport import resolve_config

    for name in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG", "HIL_HUB_PORT"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))  # no ~/.canrc
    monkeypatch.chdir(tmp_path)
    config = resolve_config(None)
    assert (config["interface"], config["channel"], config["host"], config["port"]) == (
        "socketcand", "hil0", "127.0.0.1", 29536,
    )  # fmt: skip


def test_a_frame_sent_just_before_the_sender_leaves_is_still_delivered() -> None:
    """The flaky-spoofer case: a client sends a frame and closes its socket with frames of ours
    unread (so the connection is reset); the hub's next write to it fails before it has read that
    last frame. Driven step by step, without the hub's thread, so the order is the failing one."""

    hub = Hub(port=0)
    hub.bind()
    socks = []
    try:
        join_stepped(hub, 3, socks)  # listener, talker, leaver, settled in
        listener, talker, leaver = socks
        clients = dict(zip(("listener", "talker", "leaver"), hub._clients.values(), strict=True))

        talker.sendall(b"< send 100 1 01 >")
        _settle()
        hub._read(clients["talker"])  # reaches the leaver too, which never reads it
        leaver.sendall(b"< send 200 1 02 >")
        leaver.close()  # unread input: a reset, not a FIN
        _settle()
        talker.sendall(b"< send 100 1 03 >")
        _settle()
        hub._read(clients["talker"])  # writing to the leaver fails: it is dropped
        hub._handle_departed()
        assert clients["leaver"].sock not in hub._clients

        listener.settimeout(2.0)
        got = b""
        while got.count(b">") < 3:
            got += listener.recv(256)
        frames = [tuple(f.split()[2:5:2]) for f in got.split(b">")[:3]]  # "< frame ID SECS DATA"
        # the leaver's last frame comes after the frame whose delivery found it gone
        assert frames == [(b"100", b"01"), (b"100", b"03"), (b"200", b"02")]
    finally:
        for sock in socks:
            sock.close()
        hub._close_all()


def _settle() -> None:
    """Loopback delivery is immediate, but leave the kernel a moment."""
    import time

    time.sleep(0.05)


def _raw_client(port: int):
    """A raw TCP client through the handshake, as python-can's socketcand client does it."""
    import socket

    sock = socket.create_connection(("127.0.0.1", port), timeout=2.0)
    assert sock.recv(64) == b"< hi >"
    sock.sendall(b"< open hil0 >")
    assert sock.recv(64) == b"< ok >"
    sock.sendall(b"< rawmode >")
    assert sock.recv(64) == b"< ok >"
    return sock


@pytest.mark.parametrize(
    "can_id",
    [b"-1F", b"+1F", b"0x1", b"1_F", b"-0000001", b"+0000001", b" 1F", b"800", b"FFF", b"20000000",
     b"FFFFFFFF", b"12", b"1234", b"123456789", b"\xef\xbc\x91\xef\xbc\x92\xef\xbc\x93"],
)  # fmt: skip
def test_an_id_that_is_not_3_or_8_hex_digits_in_the_can_range_is_answered_with_an_error(
    hub, hub_config: dict, can_id: bytes
) -> None:
    with open_bus(hub_config) as listener, _raw_client(hub.port) as raw:
        raw.sendall(b"< send " + can_id + b" 1 01 >")
        assert raw.recv(64) == b"< error bad frame >"
        raw.sendall(b"< send 7FF 1 AB >")  # the hub is still up and forwarding
        msg = listener.recv(2.0)
        assert msg is not None and (msg.arbitration_id, bytes(msg.data)) == (0x7FF, b"\xab")
        assert listener.recv(0.2) is None


@pytest.mark.parametrize(
    "length, data",
    [(b"-1", b"01"), (b"+1", b"01"), (b"0x1", b"01"), (b"01", b"01"), (b"9", b"1 2 3 4 5 6 7 8 9"),
     (b"1", b"-1"), (b"1", b"+1"), (b"1", b"0x1"), (b"1", b"100"), (b"1", b"1_0")],
)  # fmt: skip
def test_a_length_or_data_byte_that_is_not_plain_hex_in_range_is_answered_with_an_error(
    hub, hub_config: dict, length: bytes, data: bytes
) -> None:
    with open_bus(hub_config) as listener, _raw_client(hub.port) as raw:
        raw.sendall(b"< send 123 " + length + b" " + data + b" >")
        assert raw.recv(64) == b"< error bad frame >"
        assert listener.recv(0.2) is None


@pytest.mark.parametrize("can_id, expected", [(b"000", 0), (b"7ff", 0x7FF), (b"1FFFFFFF", 0x1FFFFFFF),
                                              (b"00000000", 0)])  # fmt: skip
def test_ids_at_the_edges_of_both_formats_are_forwarded(
    hub, hub_config: dict, can_id: bytes, expected: int
) -> None:
    with open_bus(hub_config) as listener, _raw_client(hub.port) as raw:
        raw.sendall(b"< send " + can_id + b" 0 >")
        msg = listener.recv(2.0)
        assert msg is not None and (msg.arbitration_id, msg.is_extended_id) == (expected, len(can_id) == 8)
