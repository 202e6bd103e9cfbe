"""Quoting input in error lines: short excerpts, one line."""

from __future__ import annotations

from common.text import EXCERPT_CHARS, excerpt, key_text, single_line


def test_a_short_value_is_its_repr() -> None:
    assert excerpt([1.5, "a"]) == "[1.5, 'a']"


def test_a_long_value_is_cut_to_the_excerpt_length_and_says_how_long_it_was() -> None:
    text = excerpt("x" * 1000)
    assert text == "'" + "x" * (EXCERPT_CHARS - 4) + "... (1002 characters)"


def test_an_integer_whose_repr_fails_is_named_by_its_type() -> None:
    assert excerpt(10**5000) == "<a value of type int that cannot be shown>"


def test_line_breaks_and_control_characters_are_escaped() -> None:
    assert single_line("a\nb\rc\u2028d\x00e\x85") == "a\\nb\\rc\\u2028d\\x00e\\x85"
    assert len(single_line("x\ny").splitlines()) == 1


def test_a_plain_key_is_itself_and_any_other_is_quoted() -> None:
    assert key_text("boost_bar") == "boost_bar"
    assert key_text("a\nb") == "'a\\nb'"
    assert key_text(7) == "7"
    assert key_text("k" * 100).endswith("(102 characters)")
