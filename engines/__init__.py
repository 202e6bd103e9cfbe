"""Engine files: the default Maxxforce 13 and its documented variants (see ``engines/README.md``).

An engine file is the plant's complete parameter set plus an optional ``ecu:`` section. A *variant*
names a ``base`` engine and states only what differs::

    base: maxxforce13              # a shipped engine's name, or a path relative to this file
    name: worn-injectors
    injection:                     # mappings merge key by key; lists and values replace
      timing_offset_cad: [0.6, -0.4, 0.9, -0.7, 0.5, -0.8]

``--engine`` (every command that runs the plant) and a scenario's ``engine:`` key take a shipped
engine's name (``hil run ... --engine worn-injectors``) or a path to a file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from common.text import excerpt, path_text
from common.yamlfile import read_yaml

__all__ = ["DEFAULT", "ENGINES_DIR", "EngineFileError", "names", "read_engine_data", "resolve"]

ENGINES_DIR = Path(__file__).resolve().parent
DEFAULT = "maxxforce13"  #: the engine every command runs unless told otherwise
_MAX_BASE_DEPTH = 8


class EngineFileError(ValueError):
    """The engine file cannot be used; the text is one line naming the file and the key."""


def names() -> tuple[str, ...]:
    """The shipped engines' names (file stems in this folder), the default first."""
    stems = sorted(p.stem for p in ENGINES_DIR.glob("*.yaml"))
    return tuple([DEFAULT] + [s for s in stems if s != DEFAULT])


def resolve(engine: str | Path | None, relative_to: Path | None = None) -> Path:
    """The file of ``engine``: ``None`` is the default engine, a shipped engine's name is its file
    here, anything else is a path (relative to ``relative_to`` when given and relative).

    :raises EngineFileError: a bare name that is no shipped engine and no existing file.
    """
    if engine is None:
        return ENGINES_DIR / f"{DEFAULT}.yaml"
    text = str(engine)
    if text in names():
        return ENGINES_DIR / f"{text}.yaml"
    path = Path(text).expanduser()
    if not path.is_absolute() and relative_to is not None:
        path = relative_to / path
    if path.suffix == "" and not _exists(path):
        raise EngineFileError(
            f"{path_text(text)}: no such engine; shipped engines: {', '.join(names())} (or give a path to a "
            "YAML file)"
        )
    return path


def _exists(path: Path) -> bool:
    """``path.exists()``, false for a name the system cannot even look up (too long, a NUL in it)."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def read_engine_data(engine: str | Path | None) -> tuple[str, dict[str, Any]]:
    """The engine file's mapping with every ``base`` resolved and merged in, and its source name.

    :raises EngineFileError: missing or unreadable file, bad YAML, not a mapping, a bad ``base``
        or a cycle of bases (one line naming the file).
    """
    return _read(resolve(engine), depth=0)


def _read(path: Path, depth: int) -> tuple[str, dict[str, Any]]:
    source = _display(path)
    data = read_yaml(path, "engine file", EngineFileError)
    if not isinstance(data, dict):
        raise EngineFileError(f"{source}: expected a YAML mapping, got {type(data).__name__}")
    if "base" not in data:
        return source, data
    base = data.pop("base")
    if not isinstance(base, str) or not base.strip() or len(base) > 1024 or not base.isprintable():
        problem = f"expected a shipped engine's name or a path, got {excerpt(base)}"
        raise EngineFileError(f"{source}: base: {problem}")
    if depth >= _MAX_BASE_DEPTH:
        raise EngineFileError(f"{source}: base: more than {_MAX_BASE_DEPTH} levels of bases (a cycle?)")
    try:
        base_path = resolve(base, relative_to=path.parent)
    except EngineFileError as exc:
        raise EngineFileError(f"{source}: base: {exc}") from None
    _, merged = _read(base_path, depth + 1)
    data.setdefault("name", path.stem)  # a variant is never labelled with its base's name
    return source, _merge(merged, data)


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``override`` over ``base``: mappings merge key by key (recursively), everything else replaces.
    A key the base does not have is kept, so the plant's strict loader still rejects a misspelling."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _display(path: Path) -> str:
    """A short name for messages: relative to the repository when inside it."""
    try:
        return str(path.resolve().relative_to(ENGINES_DIR.parent))
    except ValueError:
        return str(path)
