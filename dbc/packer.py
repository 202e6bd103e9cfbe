"""A compiled bit packer for the DBC's messages (Intel byte order), built once from cantools' model.

cantools' ``Message.encode``/``decode`` cost 10-20 us a frame; the nodes send and read hundreds of
frames per simulated second, so the codec compiles each message into a flat field list at load
time and packs with integer arithmetic. The layout still comes only from the DBC; a test checks
that every message packs and unpacks exactly as cantools does.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from cantools.database.can import Message as DbcMessage

from .errors import DbcError, DecodeError, EncodeError


@dataclass(frozen=True)
class _Field:
    name: str
    start: int
    mask: int
    signed: bool
    scale: float
    offset: float
    lo: float
    hi: float
    tolerance: float
    integer: bool
    mux_ids: tuple[int, ...] | None


class CompiledMessage:
    """Packs and unpacks one message. Multiplexed messages need their multiplexer signal's value."""

    def __init__(self, message: DbcMessage) -> None:
        self.name = message.name
        self.length = message.length
        self._all_ones = (1 << (8 * message.length)) - 1
        fields = []
        self.mux: _Field | None = None
        for signal in message.signals:
            if signal.byte_order != "little_endian":
                raise DbcError(
                    f"{message.name}.{signal.name}: only Intel (little-endian) signals are supported"
                )
            if signal.is_float:
                raise DbcError(f"{message.name}.{signal.name}: float signals are not supported")
            scale, offset = signal.scale, signal.offset
            field = _Field(
                name=signal.name,
                start=signal.start,
                mask=(1 << signal.length) - 1,
                signed=signal.is_signed,
                scale=scale,
                offset=offset,
                lo=signal.minimum if signal.minimum is not None else float("-inf"),
                hi=signal.maximum if signal.maximum is not None else float("inf"),
                tolerance=abs(scale) * 1e-6,
                integer=isinstance(scale, int) and isinstance(offset, int),
                mux_ids=tuple(signal.multiplexer_ids) if signal.multiplexer_ids else None,
            )
            if signal.is_multiplexer:
                self.mux = field
            fields.append(field)
        self._fields = tuple(fields)
        self._by_mux: dict[int | None, tuple[_Field, ...]] = {}
        #: per multiplexer value: the encode plan, one flat tuple per field (see :meth:`_plan_for`)
        self._plans: dict[int | None, tuple[tuple, ...]] = {}
        self._decode_plans: dict[int | None, tuple[tuple, ...]] = {}

    def _fields_for(self, mux_value: int | None) -> tuple[_Field, ...]:
        fields = self._by_mux.get(mux_value)
        if fields is None:
            fields = tuple(f for f in self._fields if f.mux_ids is None or mux_value in f.mux_ids)
            self._by_mux[mux_value] = fields
        return fields

    def _plan_for(self, mux_value: int | None) -> tuple[tuple, ...]:
        """The fields of ``mux_value`` as flat tuples for :meth:`encode`: (name, lowest and highest value
        accepted, offset, scale, mask, start, the mask clearing the field's bits, whether an int value is
        packed exactly (integer scale 1 and offset), the field)."""
        plan = self._plans.get(mux_value)
        if plan is None:
            plan = tuple(
                (f.name, f.lo - f.tolerance, f.hi + f.tolerance, f.offset, f.scale, f.mask, f.start,
                 ~(f.mask << f.start), f.integer and f.scale == 1, f)
                for f in self._fields_for(mux_value)
            )  # fmt: skip
            self._plans[mux_value] = plan
        return plan

    def encode(self, values: Mapping[str, float], strict: bool = True) -> bytearray:
        """Scaled values -> payload; unused bits are 1, and so are the bits of a NaN value (the J1939
        "not available" code of the field).

        :raises EncodeError: missing signal, unknown signal (strict) or value out of range (strict).
        """
        mux_value = None
        if self.mux is not None:
            if self.mux.name not in values:
                raise EncodeError(f'The signal "{self.mux.name}" is required for encoding.')
            mux_value = int(values[self.mux.name])
        plan = self._plans.get(mux_value) or self._plan_for(mux_value)
        if strict and len(values) != len(plan):
            names = {p[0] for p in plan}
            extra = sorted(set(values) - names)
            if extra:
                raise EncodeError(f"Expected signals of {sorted(names)}, but got unknown '{extra[0]}'")
        bits = self._all_ones
        for name, lo, hi, offset, scale, mask, start, keep, exact, f in plan:
            try:
                value = values[name]
            except KeyError:
                raise EncodeError(f'The signal "{name}" is required for encoding.') from None
            if value != value:  # NaN: J1939 "not available", every bit of the field 1 (J1939-71)
                bits |= mask << start
                continue
            if strict and not (lo <= value <= hi):
                raise EncodeError(f'Expected signal "{name}" value in {f.lo:g}..{f.hi:g}, but got {value!r}')
            if exact and isinstance(value, int):
                raw = value - offset  # exact for fields wider than a float's 53 bits (TP_DT data)
            else:
                raw = round((value - offset) / scale)
            bits = (bits & keep) | ((raw & mask) << start)
        return bytearray(bits.to_bytes(self.length, "little"))

    def decode(self, payload: bytes) -> dict[str, float]:
        """Payload -> scaled values (integers for signals with integer scale and offset).

        :raises DecodeError: wrong length or unknown multiplexer value.
        """
        if len(payload) != self.length:
            raise DecodeError(f"{self.name}: expected {self.length} data bytes, but got {len(payload)}")
        bits = int.from_bytes(payload, "little")
        mux_value = None
        if self.mux is not None:
            mux_value = (bits >> self.mux.start) & self.mux.mask
            if not any(f.mux_ids and mux_value in f.mux_ids for f in self._fields):
                raise DecodeError(f"{self.name}: expected a known {self.mux.name}, but got {mux_value}")
        plan = self._decode_plans.get(mux_value)
        if plan is None:  # (name, start, mask, largest positive raw value or -1 if unsigned, 2^length, ...)
            plan = tuple(
                (f.name, f.start, f.mask, f.mask >> 1 if f.signed else -1, f.mask + 1, f.scale, f.offset)
                for f in self._fields_for(mux_value)
            )  # fmt: skip
            self._decode_plans[mux_value] = plan
        out: dict[str, float] = {}
        for name, start, mask, top, modulus, scale, offset in plan:
            raw = (bits >> start) & mask
            if top >= 0 and raw > top:
                raw -= modulus
            out[name] = raw * scale + offset
        return out
