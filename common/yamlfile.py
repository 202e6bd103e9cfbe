"""Reading YAML input files (scenario, engine, ECU, model, controller files) with limits and one-line errors.

Every input file of the project is read here, and a file that is too big, not a regular file, not
UTF-8, not YAML, or a YAML "bomb" fails fast with one line naming the file:

- at most :data:`MAX_BYTES` bytes, and only a regular file (``/dev/zero``, a FIFO or a directory is
  refused before a byte is read);
- UTF-8 text (the first bad byte's offset is named);
- at most :data:`MAX_DEPTH` levels of nesting (no ``RecursionError``), and at most :data:`MAX_NODES`
  values once every alias is expanded (a "billion laughs" file stops after that many, in
  milliseconds); an alias to the node that holds it (a recursive structure) is refused.

The shipped files are far inside these limits (the largest, ``engines/maxxforce13.yaml``: 14 kB,
4 levels, about 600 values).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.events import AliasEvent

from .text import excerpt, path_text, single_line

__all__ = ["MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "parse_yaml", "read_yaml"]

MAX_BYTES = 256 * 1024  #: largest input file, bytes
MAX_DEPTH = 32  #: deepest nesting of lists and mappings, levels
MAX_NODES = 20_000  #: most values (scalars, lists, mappings) with every alias expanded
_PROBLEM_CHARS = 120  #: longest quote of PyYAML's own problem text


class _LimitedLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that counts nesting and expanded values while it composes the document."""

    def __init__(self, text: str, max_depth: int, max_nodes: int) -> None:
        super().__init__(text)
        self._max_depth = max_depth
        self._max_nodes = max_nodes
        self._nodes = 0  #: values composed so far, aliases counted with everything they stand for
        self._levels: list[int] = [0]  #: per open level: the greatest height of its finished children
        self._sizes: dict[int, tuple[int, int]] = {}  #: id(node) -> (values, height) once composed

    def compose_node(self, parent: Any, index: Any) -> Any:
        depth = len(self._levels) - 1
        mark = self.peek_event().start_mark
        if self.check_event(AliasEvent):
            node = super().compose_node(parent, index)
            size = self._sizes.get(id(node))
            if size is None:
                problem = "an alias inside the node it names (a recursive structure)"
                raise ComposerError(None, None, problem, mark)
            values, height = size
            self._nodes += values
        else:
            if depth >= self._max_depth:
                raise ComposerError(None, None, f"nested deeper than {self._max_depth} levels", mark)
            self._levels.append(0)
            before = self._nodes
            node = super().compose_node(parent, index)
            height = self._levels.pop() + 1
            self._nodes += 1
            values = self._nodes - before
            self._sizes[id(node)] = (values, height)
        if depth + height > self._max_depth:
            problem = f"nested deeper than {self._max_depth} levels (through an alias)"
            raise ComposerError(None, None, problem, mark)
        if self._nodes > self._max_nodes:
            problem = f"more than {self._max_nodes} values with the aliases expanded (an alias bomb?)"
            raise ComposerError(None, None, problem, mark)
        self._levels[-1] = max(self._levels[-1], height)
        return node

    def construct_bounded_int(self, node: Any) -> int:
        """A YAML integer, refused beyond 64 bits (no input of ours needs more; a 5000-digit value
        would only fail later, or slowly)."""
        value: int = self.construct_yaml_int(node)
        if not -(2**63) <= value < 2**63:
            raise ValueError(f"integer {excerpt(node.value)} is beyond 64 bits")
        return value


_LimitedLoader.add_constructor("tag:yaml.org,2002:int", _LimitedLoader.construct_bounded_int)


def _where(text: str, position: int) -> str:
    """``"line L (byte B)"`` of a character position in ``text``."""
    line = text.count("\n", 0, position) + 1
    return f"line {line} (byte {len(text[:position].encode('utf-8', 'surrogatepass'))})"


def parse_yaml(
    text: str,
    source: str,
    error: type[Exception],
    *,
    max_depth: int = MAX_DEPTH,
    max_nodes: int = MAX_NODES,
) -> Any:
    """Safe-load one YAML document within the limits; a failure is ``error("<source>: bad YAML ...")``.

    :param max_depth: deepest nesting allowed, levels.
    :param max_nodes: most values allowed with every alias expanded.
    """
    loader: _LimitedLoader | None = None
    try:
        loader = _LimitedLoader(text, max_depth, max_nodes)  # checks every character first
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = exc.problem or exc.context or type(exc).__name__
        raise error(f"{source}: bad YAML{where}: {single_line(problem, _PROBLEM_CHARS)}") from None
    except yaml.reader.ReaderError as exc:
        character = exc.character if isinstance(exc.character, int) else 0
        raise error(f"{source}: bad YAML at {_where(text, exc.position)}: character U+{character:04X} is "
                    "not allowed in YAML") from None  # fmt: skip
    except yaml.YAMLError as exc:
        raise error(f"{source}: bad YAML: {single_line(str(exc), _PROBLEM_CHARS)}") from None
    except (ValueError, TypeError, OverflowError, AttributeError, IndexError, KeyError) as exc:
        # a scalar PyYAML resolved but cannot build (an int of more than 4300 digits, ``!!float x``, ...)
        raise error(f"{source}: bad YAML: a value cannot be read ({type(exc).__name__}: "
                    f"{single_line(str(exc), _PROBLEM_CHARS)})") from None  # fmt: skip
    finally:
        if loader is not None:
            loader.dispose()


def read_yaml(
    path: str | Path,
    what: str,
    error: type[Exception],
    *,
    max_bytes: int = MAX_BYTES,
    max_depth: int = MAX_DEPTH,
    max_nodes: int = MAX_NODES,
) -> Any:
    """Read and parse a YAML file within the limits (see the module docstring).

    Every failure is one line ``error("<path>: ...")``: ``no such <what>``, ``cannot read: <reason>``,
    ``not a regular file``, ``too large``, ``not UTF-8 text (byte N)``, ``bad YAML at line N: ...``.
    """
    source = path_text(path)
    data = _read_bytes(path, source, what, error, max_bytes)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{source}: not UTF-8 text (byte {exc.start}: {excerpt(data[exc.start:exc.start + 1])}); "
                    "expected a YAML file") from None  # fmt: skip
    return parse_yaml(text, source, error, max_depth=max_depth, max_nodes=max_nodes)


def _read_bytes(path: str | Path, source: str, what: str, error: type[Exception], max_bytes: int) -> bytes:
    """The file's bytes: a regular file of at most ``max_bytes`` (a device or FIFO is never read)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise error(f"{source}: no such {what}") from None
    except OSError as exc:
        raise error(f"{source}: cannot read: {exc.strerror}") from None
    except ValueError:  # a NUL character in the path
        raise error(f"{source}: cannot read: the path holds a NUL character") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise error(f"{source}: cannot read: Is a directory")
        if not stat.S_ISREG(mode):
            raise error(f"{source}: not a regular file ({_kind(mode)}); expected a YAML {what}")
        with os.fdopen(fd, "rb", closefd=False) as stream:
            data = stream.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"{source}: cannot read: {exc.strerror}") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise error(f"{source}: too large (more than {max_bytes} bytes); expected a YAML {what}")
    return data


def _kind(mode: int) -> str:
    """What a file that is not a regular file is."""
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):  # fmt: skip
        if test(mode):
            return name
    return "not a regular file"
