"""The hub's ``send`` parser takes a data byte only as one or two plain hex digits (what python-can
sends, ``f"{x:x}"``, and its upper-case and zero-padded forms) and refuses the command otherwise
(property-based: random tokens of hex digits, signs, prefixes, underscores, other characters)."""

from __future__ import annotations

import re

from hypothesis import given, settings
from hypothesis import strategies as st

from transport.hub import parse_send

PLAIN_HEX_BYTE = re.compile(rb"[0-9a-fA-F]{1,2}")
#: Characters a token may be built of: hex digits and the near misses int(x, 16) would take.
ALPHABET = b"0123456789abcdefABCDEFxX+-_gG\xef\xbc\x91"

tokens = st.binary(min_size=1, max_size=3).map(lambda raw: bytes(ALPHABET[b % len(ALPHABET)] for b in raw))


@given(st.lists(tokens, min_size=0, max_size=8))
@settings(max_examples=500, deadline=None)
def test_a_send_is_taken_exactly_when_every_data_token_is_one_or_two_plain_hex_digits(
    data: list[bytes],
) -> None:
    command = [b"send", b"18FF1000", b"%X" % len(data), *data]
    parsed = parse_send(command)
    if all(PLAIN_HEX_BYTE.fullmatch(token) for token in data):
        assert parsed == (b"18FF1000", bytes(int(token, 16) for token in data))
    else:
        assert parsed is None


@given(st.binary(min_size=0, max_size=8))
def test_python_cans_own_text_for_any_payload_parses_back_to_that_payload(payload: bytes) -> None:
    command = [b"send", b"123", b"%X" % len(payload), *(b"%x" % byte for byte in payload)]
    assert parse_send(command) == (b"123", payload)
