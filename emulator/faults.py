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
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dbc import Codec, profile2_crc
from dbc.codec import E2E_SIGNALS

KINDS = ("drop", "delay", "freeze", "corrupt_crc", "corrupt_counter", "stop", "signal")
_KEYS = {
    "drop": {"probability"},
    "delay": {"delay_s"},
    "freeze": set(),
    "corrupt_crc": {"probability"},
    "corrupt_counter": {"mode"},
    "stop": set(),
    "signal": {"signal", "bias", "noise_std", "stuck"},
}


class FaultError(ValueError):
    """A fault definition is malformed; the text names the entry, the key and what is allowed."""


@dataclass(frozen=True)
class Fault:
    kind: str
    message: str
    start_s: float = 0.0
    end_s: float = math.inf
    probability: float = 1.0
    delay_s: float = 0.0
    mode: str = "repeat"
    signal: str | None = None
    bias: float = 0.0
    noise_std: float = 0.0
    stuck: bool = False

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


def parse_fault(raw: Any, where: str, codec: Codec) -> Fault:
    """Validate one fault mapping.

    :raises FaultError: unknown kind/key/message/signal or a value out of range.
    """
    if not isinstance(raw, dict):
        raise FaultError(f"{where}: expected a mapping with type, message, start_s, end_s ...")
    kind = raw.get("type")
    if kind not in KINDS:
        raise FaultError(f"{where}.type: expected one of {', '.join(KINDS)}, but got {kind!r}")
    allowed = {"type", "message", "start_s", "end_s"} | _KEYS[kind]
    for key in raw:
        if key not in allowed:
            raise FaultError(
                f"{where}.{key}: unknown key for a {kind} fault; allowed: {', '.join(sorted(allowed))}"
            )
    message = raw.get("message")
    if message not in codec.specs:
        raise FaultError(
            f"{where}.message: expected a DBC message ({', '.join(sorted(codec.specs))}), but got {message!r}"
        )
    spec = codec.spec(message)

    def number(key: str, lo: float, hi: float, default: float) -> float:
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= value <= hi:
            raise FaultError(f"{where}.{key}: expected a number in {lo:g}..{hi:g}, but got {value!r}")
        return float(value)

    start = number("start_s", 0.0, 1e6, 0.0)
    end = number("end_s", 0.0, math.inf, math.inf) if "end_s" in raw else math.inf
    if end <= start:
        raise FaultError(f"{where}.end_s: expected a time after start_s = {start:g} s, but got {end:g}")
    fault = Fault(kind=kind, message=message, start_s=start, end_s=end)
    if kind in ("drop", "corrupt_crc"):
        fault = _replace(fault, probability=number("probability", 0.0, 1.0, 1.0))
    if kind in ("corrupt_crc", "corrupt_counter") and not spec.is_protected:
        raise FaultError(f"{where}: {kind} needs an E2E-protected message, but {message} has no CRC/Counter")
    if kind == "delay":
        fault = _replace(fault, delay_s=number("delay_s", 0.0, 60.0, 0.0))
    if kind == "corrupt_counter":
        mode = raw.get("mode", "repeat")
        if mode not in ("repeat", "jump"):
            raise FaultError(f"{where}.mode: expected repeat or jump, but got {mode!r}")
        fault = _replace(fault, mode=mode)
    if kind == "signal":
        if spec.sender == "CONTROLLER":  # received by the engine, never encoded by it
            raise FaultError(
                f"{where}: a signal fault acts on frames the engine sends, before encoding; {message} is "
                f"sent by {spec.sender} (use drop, delay, freeze, corrupt_crc or corrupt_counter on it)"
            )
        signal = raw.get("signal")
        measured = measured_signals(codec, message)
        if signal not in measured:
            allowed = ", ".join(measured) if measured else "none: it carries no measured signal"
            raise FaultError(
                f"{where}.signal: expected a measured signal of {message} ({allowed}), but got {signal!r}"
            )
        stuck = raw.get("stuck", False)
        if not isinstance(stuck, bool):
            raise FaultError(f"{where}.stuck: expected true or false, but got {stuck!r}")
        fault = _replace(
            fault, signal=signal, bias=number("bias", -1e6, 1e6, 0.0),
            noise_std=number("noise_std", 0.0, 1e6, 0.0), stuck=stuck,
        )  # fmt: skip
    return fault


def _replace(fault: Fault, **changes: Any) -> Fault:
    return replace(fault, **changes)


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
    return parse_fault(raw, f"--fault {text}", codec)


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
            if fault.kind != "signal":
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
            if fault.kind == "signal":
                continue
            if not fault.active(t_s):
                self._frozen.pop(index, None)
                continue
            kind = fault.kind
            if kind in ("drop", "stop") and (kind == "stop" or self._rng.random() < fault.probability):
                self.applied[f"{kind}:{name}"] += 1
                return None
            if kind == "freeze":
                msg.data = bytearray(self._frozen.setdefault(index, bytes(msg.data)))
                self.applied[f"freeze:{name}"] += 1
            elif kind == "corrupt_crc" and self._rng.random() < fault.probability:
                msg.data[0] ^= 0xA5
                self.applied[f"corrupt_crc:{name}"] += 1
            elif kind == "corrupt_counter":
                counter = msg.data[1] & 0x0F
                bad = (
                    self._last_counter.get(name, counter) if fault.mode == "repeat" else (counter + 5) & 0x0F
                )
                msg.data[1] = (msg.data[1] & 0xF0) | bad
                assert spec.e2e_data_id is not None
                msg.data[0] = profile2_crc(msg.data, spec.e2e_data_id)  # a well-formed frame, wrong counter
                self.applied[f"corrupt_counter:{name}"] += 1
            elif kind == "delay" and fault.delay_s > 0:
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
