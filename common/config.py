"""Typed, frozen configuration: one loader and one style of range check for every input file.

Declare a frozen dataclass and put each field's rule next to it::

    @dataclass(frozen=True)
    class Window:
        lo_cad: float = param(-30.0, 10.9, "CAD", default=-20.0)
        names: tuple[str, ...] = param(length=(1, 6), default=("a",))

        def validate(self) -> None:             # optional: cross-field rules, run after construction
            if self.lo_cad > 0:
                raise Invalid("lo_cad", f"expected <= 0 CAD, got {self.lo_cad!r}")

    cfg = load(Window, {"lo_cad": -5}, source="f.yaml", error=MyError)   # or load_file(Window, path, ...)

Supported field types: nested dataclasses, ``tuple[T, ...]`` and ``tuple[T1, T2]``, ``dict[str, T]``,
``int`` (integers only: ``1.5`` and ``1.0`` are not, nor is a ``bool``), ``float`` (finite unless
``finite=False``), ``str``, ``bool``, ``Enum`` (spelled as the member's value when that is a string,
else its name), ``T | None``, other unions (each alternative tried in order), ``Any``. Keys absent from
the file take the field's default; a field without a default is required; unknown keys are errors.
Bounds of a tuple, table or dict field apply to every number inside it.

Every error is one line, ``"<source>: <key.path>: expected <lo>..<hi> <unit>, got <value>"`` (or
``expected one of ...``, ``unknown key; allowed: ...``, ``missing (required keys: ...)``), raised as the
caller's exception class, so each domain keeps its own error type. The semantics are those of the
plant's ``_build``: a mapping per dataclass, unknown and missing keys rejected, tuples from lists.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import types
import typing
from collections.abc import Collection, Mapping
from dataclasses import MISSING, dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from .text import excerpt, key_text, single_line
from .yamlfile import read_yaml

__all__ = [
    "Bounds", "Invalid", "Rule", "bounds", "check", "check_text", "convert", "load", "load_file", "param",
    "spelling", "unit_of",
]  # fmt: skip

T = TypeVar("T")
_META = "common.config"


class Invalid(ValueError):
    """A value breaks a rule. ``key`` is its path relative to the object being checked ("" = the
    object itself); the loader prefixes the path of that object and the source."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.message = message


@dataclass(frozen=True)
class Bounds:
    """An allowed numeric range, ``lo``/``hi`` inclusive unless ``lo_open``/``hi_open``; ``None`` = open."""

    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False

    def describe(self) -> str:
        """``"0..1 s"``, ``">= 0 s"``, ``"> 0 and <= 0.005 s"``; ``int`` limits in full (``0..65535``)."""
        unit = f" {self.unit}" if self.unit else ""
        if self.lo is not None and self.hi is not None and not (self.lo_open or self.hi_open):
            return f"{_limit(self.lo)}..{_limit(self.hi)}{unit}"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {_limit(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {_limit(self.hi)}")
        return " and ".join(parts) + unit

    def contains(self, value: float) -> bool:
        """Whether ``value`` is inside the range."""
        if self.lo is not None and not (value > self.lo if self.lo_open else value >= self.lo):
            return False
        return self.hi is None or (value < self.hi if self.hi_open else value <= self.hi)

    def check(self, key: str, value: float) -> float:
        """``value`` if inside, else :class:`Invalid` ``"<key>: expected <range>, got <value>"``."""
        if not self.contains(value):
            raise Invalid(key, f"expected {self.describe()}, got {excerpt(value)}")
        return value


def _limit(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


@dataclass(frozen=True)
class Rule:
    """What :func:`param` records on a field.

    ``bounds``: range of every number in the field; ``length``: exact or ``(min, max)`` number of
    items of a tuple; ``finite``: reject inf and nan; ``expected``: replaces the generated text of
    any error inside this field (``"<key>: expected <expected>, got <value>"``); ``key``: the name in
    the file when it differs from the attribute name.
    """

    bounds: Bounds | None = None
    length: int | tuple[int, int] | None = None
    finite: bool = True
    expected: str | None = None
    key: str | None = None


_NO_RULE = Rule()


def bounds(
    lo: float | None = None,
    hi: float | None = None,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    length: int | tuple[int, int] | None = None,
    finite: bool = True,
    expected: str | None = None,
    key: str | None = None,
) -> dict[str, Rule]:
    """Field metadata for ``field(metadata=bounds(...))`` (see :class:`Rule`)."""
    limits = Bounds(lo, hi, unit, lo_open, hi_open) if lo is not None or hi is not None else None
    return {_META: Rule(limits, length, finite, expected, key)}


def param(
    lo: float | None = None,
    hi: float | None = None,
    unit: str = "",
    *,
    default: Any = MISSING,
    default_factory: Any = MISSING,
    **rule: Any,
) -> Any:
    """A dataclass field with its rule: ``x: float = param(0.0, 1.0, "s", default=0.5)``; ``rule`` takes
    the keywords of :func:`bounds` (``lo_open``, ``hi_open``, ``length``, ``finite``, ``expected``, ``key``).

    Without ``default``/``default_factory`` the key is required in the file.
    """
    return field(default=default, default_factory=default_factory, metadata=bounds(lo, hi, unit, **rule))


def bounds_of(cls: type, name: str) -> Bounds | None:
    """The range :func:`param` declared for field ``name`` of dataclass ``cls`` (``None`` if none)."""
    return next(f for f in dataclasses.fields(cls) if f.name == name).metadata.get(_META, _NO_RULE).bounds


def unit_of(cls: type, name: str) -> str:
    """The unit :func:`param` declared for field ``name`` of dataclass ``cls`` (``""`` if none)."""
    bounds = bounds_of(cls, name)
    return bounds.unit if bounds is not None else ""


def check_text(key: str, value: str, what: str = "a name", max_chars: int = 80) -> None:
    """:class:`Invalid` unless ``value`` is 1..``max_chars`` printable characters (no line break, no
    control character): names and file paths that end up in messages, logs and file names."""
    if not value.strip() or len(value) > max_chars or not value.isprintable():
        raise Invalid(key, f"expected {what} of 1..{max_chars} printable characters, got {excerpt(value)}")


def spelling(member: enum.Enum) -> str:
    """How an enum member is written in a file: its value if that is a string, else its name."""
    return member.value if isinstance(member.value, str) else member.name


def _join(where: str, key: str) -> str:
    if not where:
        return key
    if not key:
        return where
    return f"{where}{key}" if key.startswith("[") else f"{where}.{key}"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(value: float) -> bool:
    """Finite as a float (an integer too large for a float is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _nan(value: float) -> bool:
    return isinstance(value, float) and math.isnan(value)


def _in(rule: Rule) -> str:
    return f" in {rule.bounds.describe()}" if rule.bounds is not None else ""


def _describe(tp: Any) -> str:
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    origin = typing.get_origin(tp)
    if origin is tuple or origin is list:
        return "a list"
    if origin is dict:
        return "a mapping"
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "one of " + ", ".join(spelling(m) for m in tp)
    return {int: "an integer", float: "a number", str: "a string", bool: "true or false"}.get(tp, str(tp))


def _length(rule: Rule, items: list[Any], where: str, value: Any) -> None:
    if rule.length is None:
        return
    lo, hi = (rule.length, rule.length) if isinstance(rule.length, int) else rule.length
    if not lo <= len(items) <= hi:
        want = f"{lo}" if lo == hi else f"{lo}..{hi}"
        raise Invalid(where, f"expected {want} values, got {len(items)}: {excerpt(value)}")


def _convert(tp: Any, value: Any, where: str, rule: Rule) -> Any:
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):  # type: ignore[arg-type]
            return value  # already built (and checked when it was)
        return _build(tp, value, where)  # type: ignore[arg-type]
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        return _union(typing.get_args(tp), value, where, rule)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise Invalid(where, f"expected a list, got {excerpt(value)}")
        items = list(value)
        if len(args) == 2 and args[1] is Ellipsis:
            _length(rule, items, where, value)
            elems = [args[0]] * len(items)
        else:
            _length(Rule(length=len(args)), items, where, value)
            elems = list(args)
        inner = dataclasses.replace(rule, length=None)
        pairs = enumerate(zip(elems, items, strict=True))
        return tuple(_convert(e, v, f"{where}[{i}]", inner) for i, (e, v) in pairs)
    if origin is dict:
        _, elem = typing.get_args(tp)
        if not isinstance(value, Mapping):
            raise Invalid(where, f"expected a mapping, got {excerpt(value)}")
        return {str(k): _convert(elem, v, _join(where, key_text(k)), rule) for k, v in value.items()}
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return _enum(tp, value, where)
    if tp is bool:
        if not isinstance(value, bool):
            raise Invalid(where, f"expected true or false, got {excerpt(value)}")
        return value
    if tp is int:
        if not isinstance(value, numbers.Integral) or isinstance(value, bool):  # 1.5 and 1.0 are not
            raise Invalid(where, f"expected an integer{_in(rule)}, got {excerpt(value)}")
        if rule.bounds is not None:
            rule.bounds.check(where, value)
        return int(value)
    if tp is float:
        number = _is_number(value) and not _nan(value)
        if not number or ((rule.finite or isinstance(value, int)) and not _finite(value)):
            raise Invalid(where, f"expected a{' finite' if rule.bounds is None else ''} number{_in(rule)}, "
                                 f"got {excerpt(value)}")  # fmt: skip
        if rule.bounds is not None:
            rule.bounds.check(where, value)  # the value as written in the file
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise Invalid(where, f"expected a string, got {excerpt(value)}")
        return value
    raise TypeError(f"{where}: common.config does not support the type {tp!r}")


def _union(args: tuple[Any, ...], value: Any, where: str, rule: Rule) -> Any:
    if value is None and type(None) in args:
        return None
    options = [a for a in args if a is not type(None)]
    errors: list[Invalid] = []
    for option in options:
        try:
            return _convert(option, value, where, rule)
        except Invalid as exc:
            errors.append(exc)
    deepest = max(errors, key=lambda e: len(e.key))
    if len(options) == 1 or len(deepest.key) > len(where):
        raise deepest  # the alternative that matched the shape and failed inside names the problem
    expected = " or ".join(_describe(o) for o in options)
    raise Invalid(where, f"expected {expected}{_in(rule)}, got {excerpt(value)}")


def _enum(tp: type[enum.Enum], value: Any, where: str) -> enum.Enum:
    if isinstance(value, tp):
        return value
    for member in tp:
        if isinstance(value, str) and value.lower() in (spelling(member).lower(), member.name.lower()):
            return member
    raise Invalid(where, f"expected one of {', '.join(spelling(m) for m in tp)}, got {excerpt(value)}")


def _file_key(f: dataclasses.Field[Any]) -> str:
    rule = f.metadata.get(_META, _NO_RULE)
    return rule.key or f.name


def _field(f: dataclasses.Field[Any], tp: Any, value: Any, at: str) -> Any:
    """One field's value, converted and checked by its rule (``expected`` replaces any message)."""
    rule = f.metadata.get(_META, _NO_RULE)
    try:
        return _convert(tp, value, at, rule)
    except Invalid:
        if rule.expected is None:
            raise
        raise Invalid(at, f"expected {rule.expected}, got {excerpt(value)}") from None


def _build(cls: type[T], data: Any, where: str, keys: Collection[str] | None = None) -> T:
    fields = [f for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
    names = [_file_key(f) for f in fields]
    if not isinstance(data, Mapping):
        raise Invalid(where, f"expected a mapping with keys {', '.join(names)}, got {excerpt(data)}")
    allowed = [n for n in names if keys is None or n in keys]
    for key in data:
        if key not in allowed:
            raise Invalid(_join(where, key_text(key)), f"unknown key; allowed: {', '.join(sorted(allowed))}")
    required = [_file_key(f) for f in fields if f.default is MISSING and f.default_factory is MISSING]
    for key in required:
        if key not in data:
            raise Invalid(_join(where, key), f"missing (required keys: {', '.join(required)})")
    hints = typing.get_type_hints(cls)
    kw: dict[str, Any] = {}
    for f in fields:
        key = _file_key(f)
        if key not in data:
            continue
        kw[f.name] = _field(f, hints[f.name], data[key], _join(where, key))
    try:
        obj = cls(**kw)
        check = getattr(obj, "validate", None)
        if callable(check):
            check()
    except Invalid as exc:
        raise Invalid(_join(where, exc.key), exc.message) from None
    except ValueError as exc:  # a __post_init__ of the class's own
        raise Invalid(where, single_line(str(exc), 200)) from None
    return obj


def check(obj: Any) -> None:
    """Apply the field rules and the ``validate`` hook to an already-built dataclass instance, so a
    class can call it from ``__post_init__`` and refuse bad direct construction too.

    :raises Invalid: naming the field.
    """
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        if f.init:
            _field(f, hints[f.name], getattr(obj, f.name), _file_key(f))
    validate = getattr(obj, "validate", None)
    if callable(validate):
        validate()


def _raise(error: type[Exception], source: str | None, exc: Invalid) -> typing.NoReturn:
    text = single_line(str(exc) or "invalid")
    raise error(f"{single_line(source)}: {text}" if source else text) from None


def load(
    cls: type[T],
    data: Any,
    *,
    source: str | None,
    error: type[Exception],
    where: str = "",
    keys: Collection[str] | None = None,
) -> T:
    """Build and check a frozen dataclass from parsed YAML.

    :param source: names the input in every message (a file path, ``"--fault drop:X"``); ``None``: none.
    :param error: the exception class raised, with one line ``"<source>: <where.key>: <problem>"``.
    :param where: key path of ``data`` inside the file (``"ecu"``, ``"faults[2]"``).
    :param keys: only these file keys may appear (default: every field).
    """
    try:
        return _build(cls, data, where, keys)
    except Invalid as exc:
        _raise(error, source, exc)


def convert(
    tp: Any, value: Any, *, source: str | None, error: type[Exception], where: str, rule: Rule = _NO_RULE
) -> Any:
    """Check and convert one value to type ``tp`` (same rules and messages as a field)."""
    try:
        return _convert(tp, value, where, rule)
    except Invalid as exc:
        _raise(error, source, exc)


def load_file(
    cls: type[T],
    path: str | Path,
    *,
    what: str,
    error: type[Exception],
    empty_ok: bool = False,
) -> T:
    """Read a YAML file (see :func:`common.yamlfile.read_yaml`) and :func:`load` it, naming the path.

    :param what: the kind of file for "no such <what>".
    :param empty_ok: an empty file gives the defaults (else it is "expected a mapping").
    """
    data = read_yaml(path, what, error)
    if data is None and empty_ok:
        data = {}
    return load(cls, data, source=str(path), error=error)
