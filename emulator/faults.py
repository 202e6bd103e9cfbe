"""Fault injection on the engine's transmit path, per scenario (``faults:``) or command line (``--fault``).

Faults act on the frames the engine sends and on the frames it receives (naming SOI_CMD or
CTRL_STATUS injects on the receive side: a lost, delayed or corrupted controller command).
Every fault has an active window ``[start_s, end_s)`` in simulated time (``end_s`` omitted = to the
end) and names the message it acts on. Kinds:

``drop``            drop the frame with ``probability`` (default 1).
``delay``           hold the frame back by ``delay_s`` of simulated time (order among delayed frames kept).
``freeze``          resend the payload the message had when the fault began (counter and CRC included,
                    so E2E receivers see repeated counters).
``corrupt_crc``     flip the CRC byte with ``probability`` (E2E-protected messages only).
``corrupt_counter`` ``mode: repeat`` sends the previous counter again, ``mode: jump`` skips 5 values.
``stop``            the message is not sent at all (``drop`` with probability 1, kept for readability).
``signal``          a measured signal of the message: ``bias`` (added), ``noise_std`` (Gaussian), or
                    ``stuck: true`` (held at its value when the fault began); before encoding, so the
                    frame stays well-formed.

Command-line form: ``KIND:MESSAGE[:SIGNAL][:key=value...]``, e.g.
``drop:COMBUSTION:probability=0.3:start_s=5`` or ``signal:AIRPATH:IntakeManifoldPressure:bias=10``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from common.config import Invalid, convert, load, param
from common.text import excerpt, key_text, single_line
from dbc import Codec, profile2_crc
from dbc.codec import E2E_SIGNALS


class FaultKind(StrEnum):
    """What a fault does to its message (see the module docstring)."""

    DROP = "drop"
    DELAY = "delay"
    FREEZE = "freeze"
    CORRUPT_CRC = "corrupt_crc"
    CORRUPT_COUNTER = "corrupt_counter"
    STOP = "stop"
    SIGNAL = "signal"


class CounterMode(StrEnum):
    """How ``corrupt_counter`` corrupts the alive counter."""

    REPEAT = "repeat"  #: send the previous counter again
    JUMP = "jump"  #: skip 5 values


KINDS = tuple(kind.value for kind in FaultKind)
_COMMON_KEYS = ("type", "message", "start_s", "end_s")
#: The keys each kind takes besides :data:`_COMMON_KEYS`.
_KEYS = {
    FaultKind.DROP: ("probability",),
    FaultKind.DELAY: ("delay_s",),
    FaultKind.FREEZE: (),
    FaultKind.CORRUPT_CRC: ("probability",),
    FaultKind.CORRUPT_COUNTER: ("mode",),
    FaultKind.STOP: (),
    FaultKind.SIGNAL: ("signal", "bias", "noise_std", "stuck"),
}


class FaultError(ValueError):
    """A fault definition is malformed; the text names the entry, the key and what is allowed."""


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` (``type:`` in a file) on ``message`` during ``[start_s, end_s)`` of simulated
    time, with the settings of its kind (the others keep their defaults)."""

    kind: FaultKind = param(key="type")
    message: str = ""
    start_s: float = param(0.0, 1e6, "s", default=0.0)
    end_s: float = param(0.0, None, "s", default=math.inf, finite=False)
    probability: float = param(0.0, 1.0, default=1.0)
    delay_s: float = param(0.0, 60.0, "s", default=0.0)
    mode: CounterMode = CounterMode.REPEAT
    signal: str | None = None
    bias: float = param(-1e6, 1e6, "(signal unit)", default=0.0)
    noise_std: float = param(0.0, 1e6, "(signal unit)", default=0.0)
    stuck: bool = False

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s

    def validate(self) -> None:
        """The window must not be empty."""
        if self.end_s <= self.start_s:
            raise Invalid("end_s", f"expected a time after start_s = {self.start_s:g} s, got {self.end_s:g}")


def parse_fault(raw: Any, where: str, codec: Codec, source: str | None = None) -> Fault:
    """Validate one fault mapping; ``where`` is its key path (``faults[2]``), ``source`` names the input.

    :raises FaultError: unknown kind/key/message/signal or a value out of range, one line
        ``"[<source>: ]<where>.<key>: ..."``.
    """
    if not isinstance(raw, Mapping):
        raise _error(source, where, "expected a mapping with type, message, start_s, end_s ...")
    kind = convert(FaultKind, raw.get("type"), source=source, error=FaultError, where=_at(where, "type"))
    allowed = _COMMON_KEYS + _KEYS[kind]
    for key in raw:
        if key not in allowed:
            problem = f"unknown key for a {kind} fault; allowed: {', '.join(sorted(allowed))}"
            raise _error(source, _at(where, key_text(key)), problem)
    message = raw.get("message")
    if not isinstance(message, str) or message not in codec.specs:
        problem = f"expected a DBC message ({', '.join(sorted(codec.specs))}), got {excerpt(message)}"
        raise _error(source, _at(where, "message"), problem)
    spec = codec.spec(message)
    if kind in (FaultKind.CORRUPT_CRC, FaultKind.CORRUPT_COUNTER) and not spec.is_protected:
        problem = f"{kind} needs an E2E-protected message, but {message} has no CRC/Counter"
        raise _error(source, where, problem)
    if kind is FaultKind.SIGNAL:
        if spec.sender == "CONTROLLER":  # received by the engine, never encoded by it
            problem = (
                f"a signal fault acts on frames the engine sends, before encoding; {message} is sent by "
                f"{spec.sender} (use drop, delay, freeze, corrupt_crc or corrupt_counter on it)"
            )
            raise _error(source, where, problem)
        measured = measured_signals(codec, message)
        if raw.get("signal") not in measured:
            listed = ", ".join(measured) if measured else "none: it carries no measured signal"
            problem = f"expected a measured signal of {message} ({listed}), got {excerpt(raw.get('signal'))}"
            raise _error(source, _at(where, "signal"), problem)
    return load(Fault, raw, source=source, error=FaultError, where=where)


def _at(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _error(source: str | None, where: str, problem: str) -> FaultError:
    text = single_line(f"{where}: {problem}" if where else problem)
    return FaultError(f"{single_line(source)}: {text}" if source else text)


def measured_signals(codec: Codec, message: str) -> tuple[str, ...]:
    """The signals of a message a ``signal`` fault may act on: not the codec's CRC/Counter, not a
    multiplexer, not the identifying Cylinder/Cycle fields, and present in every frame of it."""
    db_message = codec.database.get_message_by_name(message)
    excluded = set(E2E_SIGNALS) | {"Cylinder", "Cycle", "CycleLow", "Page"}
    return tuple(
        s.name
        for s in db_message.signals
        if s.name not in excluded and not s.is_multiplexer and not s.multiplexer_ids
    )


def parse_cli_fault(text: str, codec: Codec) -> Fault:
    """``KIND:MESSAGE[:SIGNAL][:key=value...]`` -> :class:`Fault` (see the module docstring)."""
    parts = text.split(":")
    if len(parts) < 2:
        raise FaultError(f"--fault {text}: expected KIND:MESSAGE[:SIGNAL][:key=value...]")
    raw: dict[str, Any] = {"type": parts[0], "message": parts[1]}
    for part in parts[2:]:
        if "=" not in part:
            raw["signal"] = part
            continue
        key, value = part.split("=", 1)
        if value in ("true", "false"):
            raw[key] = value == "true"
        else:
            try:
                raw[key] = float(value)
            except ValueError:
                raw[key] = value
    return parse_fault(raw, "", codec, source=f"--fault {text}")


@dataclass
class FaultInjector:
    """Applies faults to the engine's outgoing frames; counts what it did per fault kind and message."""

    codec: Codec
    faults: tuple[Fault, ...]
    seed: int = 0
    applied: Counter[str] = field(default_factory=Counter)
    _rng: np.random.Generator = field(init=False)
    _frozen: dict[int, bytes] = field(default_factory=dict)
    _stuck: dict[int, float] = field(default_factory=dict)
    _last_counter: dict[str, int] = field(default_factory=dict)
    _delayed: list[tuple[float, int, str, Any]] = field(default_factory=list)
    _seq: int = 0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed + 7919)
        self._by_message: dict[str, list[tuple[int, Fault]]] = {}
        for index, fault in enumerate(self.faults):
            self._by_message.setdefault(fault.message, []).append((index, fault))

    def signals(self, name: str, values: dict[str, float], t_s: float) -> dict[str, float]:
        """Signal-level faults (before encoding); the result is saturated to the DBC ranges, as a
        sensor frame saturates."""
        original = values
        for index, fault in self._by_message.get(name, ()):
            if fault.kind is not FaultKind.SIGNAL:
                continue
            if not fault.active(t_s):
                self._stuck.pop(index, None)
                continue
            assert fault.signal is not None
            if fault.signal not in values:  # not in this frame (e.g. another multiplexer page)
                continue
            value = values[fault.signal]
            if fault.stuck:
                value = self._stuck.setdefault(index, value)
            value += fault.bias
            if fault.noise_std > 0:
                value += float(self._rng.normal(0.0, fault.noise_std))
            values = {**values, fault.signal: value}
            self.applied[f"signal:{name}"] += 1
        return self.codec.saturate(name, values) if values is not original else values

    def frame(self, name: str, msg: Any, t_s: float) -> Any | None:
        """Frame-level faults: returns the frame to send now, or ``None`` (dropped or delayed)."""
        faults = self._by_message.get(name)
        if not faults:
            return msg
        spec = self.codec.spec(name)
        for index, fault in faults:
            if fault.kind is FaultKind.SIGNAL:
                continue
            if not fault.active(t_s):
                self._frozen.pop(index, None)
                continue
            kind = fault.kind
            stop = kind is FaultKind.STOP
            if kind in (FaultKind.DROP, FaultKind.STOP) and (stop or self._rng.random() < fault.probability):
                self.applied[f"{kind}:{name}"] += 1
                return None
            if kind is FaultKind.FREEZE:
                msg.data = bytearray(self._frozen.setdefault(index, bytes(msg.data)))
                self.applied[f"freeze:{name}"] += 1
            elif kind is FaultKind.CORRUPT_CRC and self._rng.random() < fault.probability:
                msg.data[0] ^= 0xA5
                self.applied[f"corrupt_crc:{name}"] += 1
            elif kind is FaultKind.CORRUPT_COUNTER:
                counter = msg.data[1] & 0x0F
                repeat = fault.mode is CounterMode.REPEAT
                bad = self._last_counter.get(name, counter) if repeat else (counter + 5) & 0x0F
                msg.data[1] = (msg.data[1] & 0xF0) | bad
                assert spec.e2e_data_id is not None
                msg.data[0] = profile2_crc(msg.data, spec.e2e_data_id)  # a well-formed frame, wrong counter
                self.applied[f"corrupt_counter:{name}"] += 1
            elif kind is FaultKind.DELAY and fault.delay_s > 0:
                self._seq += 1
                self._delayed.append((t_s + fault.delay_s, self._seq, name, msg))
                self.applied[f"delay:{name}"] += 1
                return None
        if spec.is_protected:
            self._last_counter[name] = msg.data[1] & 0x0F
        return msg

    def due(self, t_s: float) -> list[tuple[str, Any]]:
        """Delayed frames whose time has come, in order."""
        if not self._delayed:
            return []
        ready = sorted(d for d in self._delayed if d[0] <= t_s)
        self._delayed = [d for d in self._delayed if d[0] > t_s]
        return [(name, msg) for _, _, name, msg in ready]
