"""Quoting input in one-line error messages: a short excerpt of a value, and text kept on one line.

Every input error is one line (see ``common.config``); a bad value is quoted by :func:`excerpt`, at most
:data:`EXCERPT_CHARS` characters of its ``repr``, so a huge or hostile value never makes a huge message.
"""

from __future__ import annotations

from typing import Any

__all__ = ["EXCERPT_CHARS", "PATH_CHARS", "excerpt", "key_text", "path_text", "single_line"]

#: The longest quote of a bad value in an error line, characters.
EXCERPT_CHARS = 40
#: The longest file path shown in an error line, characters (longer ones lose their middle).
PATH_CHARS = 160

#: Every control character (``str.splitlines`` breaks a line at some of them), with its escape.
_CONTROLS = {c: repr(chr(c))[1:-1] for c in (*range(0x20), 0x7F, 0x85, 0x2028, 0x2029)}


def excerpt(value: Any, limit: int = EXCERPT_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters (``...`` and the full length appended when cut).

    Never raises: a value whose ``repr`` fails (e.g. an integer of more than 4300 digits) is named by
    its type. The result holds no line break or other control character.
    """
    try:
        text = repr(value)
    except Exception:
        return f"<a value of type {type(value).__name__} that cannot be shown>"
    text = single_line(text)
    if len(text) <= limit:
        return text
    return f"{text[: max(limit - 3, 1)]}... ({len(text)} characters)"


def single_line(text: str, limit: int | None = None) -> str:
    """``text`` with every control character escaped (``\\n`` for a newline), cut to ``limit`` characters."""
    flat = text.translate(_CONTROLS)
    if limit is not None and len(flat) > limit:
        return flat[: max(limit - 3, 1)] + "..."
    return flat


def key_text(key: Any) -> str:
    """A file key as it appears in a key path (``faults[2].message``): itself when it is a short,
    plain string, else its :func:`excerpt` (so a key with a line break or 10,000 characters is quoted)."""
    text = key if isinstance(key, str) else ""
    if text and len(text) <= EXCERPT_CHARS and text.isprintable() and text.strip() == text:
        return text
    return excerpt(key)


def path_text(path: object) -> str:
    """A file path as an error line names it: on one line, and at most :data:`PATH_CHARS` characters
    (a longer one keeps its start and its end, the file's name)."""
    text = single_line(str(path))
    if len(text) <= PATH_CHARS:
        return text
    half = (PATH_CHARS - 3) // 2
    return f"{text[:half]}...{text[-half:]}"
