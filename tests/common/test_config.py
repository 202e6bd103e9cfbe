"""The typed configuration loader: what it accepts, and the one-line error for each mistake."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from common.config import Bounds, Invalid, bounds, check, convert, load, load_file, param


class LoadError(ValueError):
    """The caller's own error class."""


class Colour(enum.StrEnum):
    RED = "red"
    DARK_BLUE = "dark_blue"


class Level(enum.IntEnum):
    LOW = 0
    HIGH = 1


@dataclass(frozen=True)
class Inner:
    gain: float = param(0.0, 2.0, "-", default=1.0)
    count: int = param(1, 10, default=3)


@dataclass(frozen=True)
class Outer:
    name: str
    period_s: float = param(0.0, 1.0, "s", lo_open=True, default=0.5)
    window: tuple[float, float] = param(-30.0, 10.0, "CAD", default=(-20.0, 5.0))
    order: tuple[int, ...] = param(1, 6, length=6, default=(1, 5, 3, 6, 2, 4))
    inner: Inner = field(default_factory=Inner)
    colour: Colour = Colour.RED
    level: Level = Level.LOW
    enabled: bool = False
    limit: float | None = param(0.0, 5.0, "bar", default=None)
    ramps: float | dict[str, float] = param(0.0, 600.0, "s", default=0.0)
    end_s: float = param(0.0, None, "s", default=math.inf, finite=False)
    kind: str = param(key="type", default="x")

    def validate(self) -> None:
        if self.window[0] >= self.window[1]:
            raise Invalid("window", f"expected min < max, got {list(self.window)!r}")


def _load(data: object) -> Outer:
    return load(Outer, data, source="f.yaml", error=LoadError)


def _error(data: object) -> str:
    with pytest.raises(LoadError) as info:
        _load(data)
    text = str(info.value)
    assert "\n" not in text
    return text


def test_absent_keys_take_the_declared_defaults() -> None:
    assert _load({"name": "a"}) == Outer(name="a")


def test_values_are_converted_to_the_declared_types() -> None:
    cfg = _load(
        {"name": "a", "period_s": 1, "window": [-10, 2], "order": [1, 2, 3, 4, 5, 6],
         "inner": {"count": 4}, "colour": "dark_blue", "level": "HIGH", "enabled": True, "limit": 2,
         "ramps": {"phi": 1}, "type": "y"}
    )  # fmt: skip
    assert cfg.period_s == 1.0 and isinstance(cfg.period_s, float)
    assert cfg.window == (-10.0, 2.0) and cfg.order == (1, 2, 3, 4, 5, 6)
    assert cfg.inner == Inner(gain=1.0, count=4) and isinstance(cfg.inner.count, int)
    assert (cfg.colour, cfg.level, cfg.enabled, cfg.limit) == (Colour.DARK_BLUE, Level.HIGH, True, 2.0)
    assert cfg.ramps == {"phi": 1.0} and cfg.kind == "y"


def test_a_number_out_of_range_names_file_key_range_unit_and_value() -> None:
    assert _error({"name": "a", "inner": {"gain": 3}}) == "f.yaml: inner.gain: expected 0..2 -, got 3"


def test_an_exclusive_bound_is_spelled_out() -> None:
    assert _error({"name": "a", "period_s": 0}) == "f.yaml: period_s: expected > 0 and <= 1 s, got 0"


def test_a_non_number_where_a_number_belongs_says_what_is_allowed() -> None:
    assert _error({"name": "a", "inner": {"gain": "high"}}) == (
        "f.yaml: inner.gain: expected a number in 0..2 -, got 'high'"
    )


@pytest.mark.parametrize("value", [True, math.nan, math.inf])
def test_booleans_and_non_finite_values_are_not_numbers(value: object) -> None:
    assert "inner.gain: expected a number in 0..2" in _error({"name": "a", "inner": {"gain": value}})


def test_infinity_is_allowed_where_the_field_says_so() -> None:
    assert _load({"name": "a", "end_s": math.inf}).end_s == math.inf


def test_an_integer_field_rejects_fractions_and_booleans() -> None:
    text = _error({"name": "a", "inner": {"count": 2.5}})
    assert "inner.count: expected an integer in 1..10, got 2.5" in text
    assert "inner.count: expected an integer" in _error({"name": "a", "inner": {"count": True}})


def test_an_integer_field_rejects_a_float_even_when_it_is_whole() -> None:
    text = _error({"name": "a", "inner": {"count": 4.0}})
    assert "inner.count: expected an integer in 1..10, got 4.0" in text


def test_a_long_bad_value_is_quoted_as_a_short_excerpt() -> None:
    text = _error({"name": "a", "inner": {"gain": "x" * 10_000}})
    assert text.startswith("f.yaml: inner.gain: expected a number in 0..2 -, got 'xxxx")
    assert len(text) < 120 and "(10002 characters)" in text


def test_a_key_with_a_line_break_stays_on_one_line() -> None:
    text = _error({"name": "a", "bad\nkey": 1})
    assert "\n" not in text and "'bad\\nkey': unknown key" in text


def test_an_integer_too_large_for_a_float_is_not_a_finite_number() -> None:
    assert "inner.gain: expected a number in 0..2" in _error({"name": "a", "inner": {"gain": 10**400}})


def test_every_element_of_a_tuple_is_range_checked_by_index() -> None:
    assert _error({"name": "a", "window": [-10, 50]}) == "f.yaml: window[1]: expected -30..10 CAD, got 50"


def test_a_tuple_of_the_wrong_length_is_an_error() -> None:
    assert "order: expected 6 values, got 3" in _error({"name": "a", "order": [1, 2, 3]})
    assert "window: expected 2 values, got 1" in _error({"name": "a", "window": [1]})


def test_an_unknown_key_lists_the_allowed_ones() -> None:
    text = _error({"name": "a", "inner": {"gian": 1}})
    assert text == "f.yaml: inner.gian: unknown key; allowed: count, gain"


def test_a_missing_required_key_is_named() -> None:
    assert _error({}) == "f.yaml: name: missing (required keys: name)"


def test_a_non_mapping_is_an_error_listing_the_keys() -> None:
    assert _error([1]).startswith("f.yaml: expected a mapping with keys name, period_s")


def test_an_enum_lists_its_spellings() -> None:
    assert _error({"name": "a", "colour": "green"}) == (
        "f.yaml: colour: expected one of red, dark_blue, got 'green'"
    )
    assert "level: expected one of LOW, HIGH, got 'max'" in _error({"name": "a", "level": "max"})


def test_a_boolean_must_be_true_or_false() -> None:
    assert "enabled: expected true or false, got 'yes'" in _error({"name": "a", "enabled": "yes"})


def test_optional_accepts_null() -> None:
    assert _load({"name": "a", "limit": None}).limit is None


def test_a_union_reports_the_error_of_the_alternative_that_matched_the_shape() -> None:
    assert "ramps.phi: expected 0..600 s, got -1" in _error({"name": "a", "ramps": {"phi": -1}})
    assert "ramps: expected a number or a mapping in 0..600 s, got 'x'" in _error({"name": "a", "ramps": "x"})


def test_the_validate_hook_runs_after_construction_with_its_key_prefixed() -> None:
    assert _error({"name": "a", "window": [3, 1]}) == "f.yaml: window: expected min < max, got [3.0, 1.0]"


def test_the_file_may_spell_a_key_differently_from_the_attribute() -> None:
    assert "type" in _error({"name": "a", "kind": "y"})


PAIR = "[a, b] in 0..1"


def test_an_expected_override_replaces_the_message_of_the_whole_field() -> None:
    @dataclass(frozen=True)
    class Pair:
        pair: tuple[float, float] = field(default=(0.0, 1.0), metadata=bounds(0, 1, expected=PAIR))

    with pytest.raises(LoadError, match=r"^pair: expected \[a, b\] in 0..1, got \[0, 5\]$"):
        load(Pair, {"pair": [0, 5]}, source=None, error=LoadError)


def test_where_prefixes_every_key_path() -> None:
    with pytest.raises(LoadError, match=r"^e\.yaml: ecu\.gain: expected 0..2"):
        load(Inner, {"gain": 9}, source="e.yaml", error=LoadError, where="ecu")


def test_keys_restricts_which_fields_may_appear() -> None:
    with pytest.raises(LoadError, match=r"count: unknown key; allowed: gain"):
        load(Inner, {"count": 2}, source="s", error=LoadError, keys={"gain"})


def test_convert_checks_a_single_value() -> None:
    assert convert(Colour, "red", source=None, error=LoadError, where="c") is Colour.RED
    with pytest.raises(LoadError, match="^x: c: expected one of"):
        convert(Colour, "blue", source="x", error=LoadError, where="c")


def test_bounds_describe_and_check() -> None:
    assert Bounds(0, None, "s").describe() == ">= 0 s"
    assert Bounds(None, 5, "bar", hi_open=True).describe() == "< 5 bar"
    with pytest.raises(Invalid, match="^t: expected 0..20 s, got 30$"):
        Bounds(0, 20, "s").check("t", 30)


def test_integer_limits_are_written_in_full() -> None:
    assert Bounds(0, 2**31 - 1).describe() == "0..2147483647"
    assert Bounds(1_000_000.0, None, "Pa").describe() == ">= 1e+06 Pa"  # a float limit stays short


def test_load_file_names_the_path(tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    path.write_text("name: a\ninner: {gain: 5}\n", encoding="utf-8")
    with pytest.raises(LoadError, match=rf"^{path}: inner.gain: expected 0..2"):
        load_file(Outer, path, what="config file", error=LoadError)
    with pytest.raises(LoadError, match="no such config file"):
        load_file(Outer, tmp_path / "none.yaml", what="config file", error=LoadError)


def test_an_empty_file_gives_the_defaults_when_allowed(tmp_path: Path) -> None:
    path = tmp_path / "empty.yaml"
    path.write_text("", encoding="utf-8")
    assert load_file(Inner, path, what="f", error=LoadError, empty_ok=True) == Inner()
    with pytest.raises(LoadError, match="expected a mapping"):
        load_file(Inner, path, what="f", error=LoadError)


@dataclass(frozen=True)
class SelfChecked:
    gain: float = param(0.0, 2.0, default=1.0)

    def __post_init__(self) -> None:
        check(self)


def test_check_refuses_a_bad_direct_construction_too() -> None:
    with pytest.raises(Invalid, match=r"^gain: expected 0..2, got 5$"):
        SelfChecked(gain=5)
    assert load(SelfChecked, {"gain": 1.5}, source="s", error=LoadError).gain == 1.5
    with pytest.raises(LoadError, match=r"^s: gain: expected 0..2, got 5$"):
        load(SelfChecked, {"gain": 5}, source="s", error=LoadError)
