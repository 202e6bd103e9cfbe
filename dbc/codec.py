"""The shared codec: every frame of the HIL bus is built and read here, from ``maxxforce13.dbc``.

Both the emulator and the controller use only this module (and never each other). Nothing about a
frame (identifier, layout, scaling, cycle time, E2E data ID) is written anywhere but the DBC.

Vocabulary follows cantools: *scaled* values are physical (rpm, kPa, CAD), *raw* values are the
integers on the wire. Encoding is strict by default (out-of-range or unknown signals raise).

Decoding matches J1939 parameter groups regardless of priority and source address (the source
address of the DBC identifier is only the default sender); the sender is reported in
:attr:`Decoded.source_address`.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import can
import cantools
import cantools.database
from cantools.database.can import Message as DbcMessage

from . import e2e, j1939
from .errors import DbcError, EncodeError, UnknownMessageError
from .packer import CompiledMessage

DEFAULT_DBC = "maxxforce13.dbc"


class Role(enum.Enum):
    """Signal roles the codec fills itself (opendbc's COUNTER/CHECKSUM, registered explicitly)."""

    CRC = "crc"
    COUNTER = "counter"


#: Signals of an ``E2EProfile = P2`` message that the codec owns, and where profile 2 puts them.
E2E_SIGNALS: dict[str, tuple[Role, int, int]] = {
    "CRC": (Role.CRC, 0, 8),
    "Counter": (Role.COUNTER, 8, 4),
}


@dataclass(frozen=True)
class MessageSpec:
    """What the DBC says about one message, in the units the nodes use."""

    name: str
    frame_id: int
    length: int
    sender: str
    cycle_time_s: float | None
    e2e_data_id: int | None
    signal_names: tuple[str, ...]

    @property
    def pgn(self) -> int:
        return j1939.unpack(self.frame_id).pgn

    @property
    def default_source_address(self) -> int:
        return self.frame_id & 0xFF

    @property
    def is_protected(self) -> bool:
        return self.e2e_data_id is not None


@dataclass(frozen=True)
class Decoded:
    """A decoded frame: message name, scaled signal values, the sender's address and the timestamp (s)."""

    name: str
    signals: dict[str, float | int]
    source_address: int
    timestamp: float


def _attribute(message: DbcMessage, database: cantools.database.Database, name: str) -> object:
    """A message attribute's value, the definition's default when unset; ENUM values as their name."""
    attrs = message.dbc.attributes if message.dbc else {}
    definition = database.dbc.attribute_definitions.get(name) if database.dbc else None
    if name in attrs:
        value = attrs[name].value
        if definition is not None and definition.type_name == "ENUM" and isinstance(value, int):
            return definition.choices[value]
        return value
    return definition.default_value if definition is not None else None


class Codec:
    """Encode and decode the HIL bus's frames from a DBC file.

    :param path: DBC file; the shipped ``dbc/maxxforce13.dbc`` when ``None``.
    :raises DbcError: when an E2E-protected message lacks the CRC/Counter layout of profile 2.
    """

    def __init__(self, path: str | Path | None = None) -> None:
        if path is None:
            with resources.as_file(resources.files(__package__) / DEFAULT_DBC) as dbc_path:
                self.database = cantools.database.load_file(str(dbc_path), strict=True)
            self.path = Path(str(resources.files(__package__) / DEFAULT_DBC))
        else:
            self.path = Path(path)
            self.database = cantools.database.load_file(str(path), strict=True)
        self._by_name: dict[str, DbcMessage] = {}
        self._by_group: dict[int, DbcMessage] = {}
        self._by_pdu1: dict[int, DbcMessage] = {}  #: PDU1 messages by PGN (destination bits all 1)
        self._specs: dict[str, MessageSpec] = {}
        self._tx_counters: dict[int, int] = {}
        self._ranges: dict[str, dict[str, tuple[float, float]]] = {}
        self._compiled: dict[str, CompiledMessage] = {}
        #: per message name: (frame id, E2E data id or None, compiled packer), the encoder's one look-up
        self._encoders: dict[str, tuple[int, int | None, CompiledMessage]] = {}
        for message in self.database.messages:
            spec = self._make_spec(message)
            self._by_name[message.name] = message
            self._by_group[j1939.group_key(message.frame_id)] = message
            if j1939.is_pdu1(message.frame_id):
                self._by_pdu1[j1939.group_key(message.frame_id) | 0xFF00] = message
            self._specs[message.name] = spec
            self._compiled[message.name] = CompiledMessage(message)
            self._encoders[message.name] = (message.frame_id, spec.e2e_data_id, self._compiled[message.name])
            self._ranges[message.name] = {
                sig.name: (
                    sig.minimum if sig.minimum is not None else float("-inf"),
                    sig.maximum if sig.maximum is not None else float("inf"),
                )
                for sig in message.signals
            }

    def _make_spec(self, message: DbcMessage) -> MessageSpec:
        cycle_ms = message.cycle_time
        profile = _attribute(message, self.database, "E2EProfile")
        data_id: int | None = None
        if profile == "P2":
            data_id = int(_attribute(message, self.database, "E2EDataID"))  # type: ignore[arg-type]
            for signal_name, (_role, start, length) in E2E_SIGNALS.items():
                try:
                    signal = message.get_signal_by_name(signal_name)
                except KeyError as exc:
                    raise DbcError(f"{message.name}: E2E profile P2 needs a {signal_name} signal") from exc
                if (signal.start, signal.length) != (start, length):
                    raise DbcError(
                        f"{message.name}.{signal_name}: expected start {start} length {length}, "
                        f"but got start {signal.start} length {signal.length}"
                    )
        return MessageSpec(
            name=message.name,
            frame_id=message.frame_id,
            length=message.length,
            sender=message.senders[0] if message.senders else "",
            cycle_time_s=cycle_ms / 1000.0 if cycle_ms else None,
            e2e_data_id=data_id,
            signal_names=tuple(s.name for s in message.signals),
        )

    @classmethod
    def default(cls) -> Codec:
        """The codec of the shipped DBC (cached per process)."""
        return _default_codec()

    # -- look-up -------------------------------------------------------------------------------
    @property
    def specs(self) -> Mapping[str, MessageSpec]:
        return self._specs

    def spec(self, name: str) -> MessageSpec:
        try:
            return self._specs[name]
        except KeyError:
            raise UnknownMessageError(
                f"Expected a message of {sorted(self._specs)}, but got '{name}'"
            ) from None

    def name_of(self, arbitration_id: int) -> str | None:
        """The message name for a CAN identifier (matched by PGN and destination), or ``None``. A PDU1
        message whose DBC identifier is sent to global (DA 0xFF: Request, TP, Acknowledgement)
        matches every destination, and so does one with a specific destination (SOI_CMD) when no
        message of the DBC has that exact destination: a node checks the destination itself (the
        J1939 services drop PDU1 frames addressed to another node)."""
        key = j1939.group_key(arbitration_id)
        message = self._by_group.get(key)
        if message is None and j1939.is_pdu1(arbitration_id):  # the PGN sent to another destination
            message = self._by_pdu1.get(key | 0xFF00)
        return message.name if message is not None else None

    def acceptance_filters(self) -> list[dict[str, Any]]:
        """python-can ``can_filters`` that pass every frame :meth:`name_of` knows and nothing else: a
        PDU2 message by its parameter group, a PDU1 message by its PF byte (any destination). On
        SocketCAN the kernel applies them (a flood of foreign identifiers never reaches the node, as
        an ECU's acceptance filter keeps it out of its receive buffer); other interfaces apply them
        in hardware or in python-can. Ordered as the DBC lists its messages."""
        filters, seen = [], set()
        for message in self.database.messages:
            pdu1 = j1939.is_pdu1(message.frame_id)
            mask = j1939.PG_MASK & ~0xFF00 if pdu1 else j1939.PG_MASK
            key = (message.frame_id & mask, mask)
            if key not in seen:
                seen.add(key)
                filters.append({"can_id": key[0], "can_mask": mask, "extended": True})
        return filters

    @cached_property
    def node_addresses(self) -> dict[str, int]:
        """J1939 source address of each DBC node (attribute ``NmStationAddress``)."""
        out = {}
        for node in self.database.nodes:
            attrs = node.dbc.attributes if node.dbc else {}
            if "NmStationAddress" in attrs:
                out[node.name] = int(attrs["NmStationAddress"].value)
        return out

    def modulo(self, message: str, signal: str) -> int:
        """How a counter signal wraps: ``2 ** length`` (e.g. 65536 for COMBUSTION.Cycle)."""
        return 1 << self._message(message).get_signal_by_name(signal).length

    def maximum(self, message: str, signal: str) -> float:
        """The signal's DBC maximum (also what the nodes send for "no value", with a validity flag)."""
        return float(self._message(message).get_signal_by_name(signal).maximum)

    def choices(self, message: str, signal: str) -> dict[int, str]:
        """Value table (``VAL_``) of a signal: raw value -> name."""
        sig = self._message(message).get_signal_by_name(signal)
        return {int(k): str(v) for k, v in (sig.choices or {}).items()}

    def _message(self, name: str) -> DbcMessage:
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownMessageError(
                f"Expected a message of {sorted(self._by_name)}, but got '{name}'"
            ) from None

    # -- encode --------------------------------------------------------------------------------
    def saturate(self, name: str, values: Mapping[str, float]) -> dict[str, float]:
        """Clip scaled values into each signal's DBC range (a sensor frame saturates, it does not fail).

        :raises UnknownMessageError: no such message; KeyError-free for unknown signals is not
            promised: an unknown signal raises :class:`EncodeError`.
        """
        ranges = self._ranges.get(name)
        if ranges is None:
            self._message(name)
        assert ranges is not None
        out = {}
        for key, value in values.items():
            try:
                lo, hi = ranges[key]
            except KeyError:
                raise EncodeError(f"{name}: Expected a signal of {sorted(ranges)}, but got '{key}'") from None
            # min(max(value, lo), hi) without two calls: NaN, -0.0 and ints inside the range pass as given
            out[key] = lo if value < lo else (hi if value > hi else value)
        return out

    def encode(
        self,
        name: str,
        signals: Mapping[str, float | int],
        *,
        source_address: int | None = None,
        counter: int | None = None,
        timestamp: float = 0.0,
        strict: bool = True,
    ) -> can.Message:
        """Build the frame of message ``name`` from scaled signal values.

        Unused bits are sent as 1 (J1939). For E2E-protected messages the codec fills ``Counter``
        (next value per CAN identifier unless ``counter`` is given) and ``CRC`` (last, over the
        packed bytes); callers must not pass either.

        :param source_address: sender address to put into the identifier (default: the DBC's).
        :raises EncodeError: unknown, missing or out-of-range signal, or a caller-set CRC/Counter.
        :raises UnknownMessageError: no such message.
        """
        encoder = self._encoders.get(name)
        if encoder is None:
            self._message(name)  # raises UnknownMessageError
            raise AssertionError(name)  # pragma: no cover - every DBC message has an encoder
        arbitration_id, data_id, compiled = encoder
        if source_address is not None:
            try:
                arbitration_id = j1939.with_source_address(arbitration_id, source_address)
            except ValueError as exc:
                raise EncodeError(f"{name}: {exc}") from exc
        values = signals
        if data_id is not None:
            values = dict(signals)
            for owned in E2E_SIGNALS:
                if owned in values:
                    raise EncodeError(f"{name}.{owned}: filled by the codec, must not be given")
            if counter is None:
                counter = self._tx_counters.get(arbitration_id, -1) + 1
            counter &= 0x0F
            self._tx_counters[arbitration_id] = counter
            values["CRC"] = 0
            values["Counter"] = counter
        try:
            data = compiled.encode(values, strict=strict)
        except EncodeError as exc:
            raise EncodeError(f"{name}: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise EncodeError(f"{name}: {exc}") from exc
        if data_id is not None:
            data[0] = e2e.profile2_crc(data, data_id)
        return can.Message(timestamp=timestamp, arbitration_id=arbitration_id, is_extended_id=True, data=data)

    # -- decode --------------------------------------------------------------------------------
    def decode(self, msg: can.Message) -> Decoded:
        """Decode a frame of this DBC (no E2E check: see :class:`dbc.e2e.E2EReceiver`).

        :raises UnknownMessageError: the identifier is not in the DBC (or not an extended frame).
        :raises DecodeError: wrong length or undecodable content.
        """
        name = self.name_of(msg.arbitration_id) if msg.is_extended_id else None
        if name is None:
            raise UnknownMessageError(f"Expected a frame of the DBC, but got id 0x{msg.arbitration_id:X}")
        values = self._compiled[name].decode(bytes(msg.data))
        return Decoded(
            name=name,
            signals=values,
            source_address=msg.arbitration_id & 0xFF,
            timestamp=msg.timestamp,
        )


def unwrap_counter(field_value: int, near: int, modulo: int) -> int:
    """The integer congruent to ``field_value`` modulo ``modulo`` that is nearest to ``near``
    (a wrapped cycle counter back on the unbounded count)."""
    base = near - (near % modulo)
    candidates = (base - modulo + field_value, base + field_value, base + modulo + field_value)
    return min(candidates, key=lambda c: abs(c - near))


_DEFAULT: Codec | None = None


def _default_codec() -> Codec:
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = Codec()
    return _DEFAULT
