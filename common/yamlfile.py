"""Reading YAML input files (scenarios, engine, model and controller files) with one-line errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


def parse_yaml(text: str, source: str, error: type[Exception]) -> Any:
    """``yaml.safe_load`` whose failure is ``error("<source>: bad YAML at line N: <problem>")``."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise error(f"{source}: bad YAML{where}: {getattr(exc, 'problem', exc)}") from None


def read_yaml(path: str | Path, what: str, error: type[Exception]) -> Any:
    """Read and parse a YAML file; a missing or unreadable file is ``error("<path>: no such <what>")``.

    A file that is not UTF-8 text (e.g. a binary given by mistake) is ``error("<path>: not UTF-8 text ...")``.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{source}: no such {what}") from None
    except OSError as exc:
        raise error(f"{source}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{source}: not UTF-8 text (byte {exc.start}); expected a YAML file") from None
    return parse_yaml(text, source, error)
