"""``hil fuzz-files``: mutated input files against the nodes' own checks, and how each one ended.

Each example takes a valid file of one kind (a scenario, an engine file, an engine file's ``ecu:``
section, a controller configuration, a controller model file), mutates it once or twice
(values, types, keys, nesting, aliases, bytes, encodings; :func:`mutate`; kind ``engine-numbers``: only
numbers of the engine file, scaled by 0.5..1.5, :func:`mutate_numbers`) and gives it to the node
that reads it, in this process, as its command line would: ``python -m emulator ... --check`` or
``python -m controller ... --check`` (every input checked, no bus opened). A file the check accepts
is then run: both nodes in process for :data:`RUN_S` simulated seconds (``bench.inprocess``).
Each example ends one of three ways (:class:`Outcome`):

``exit 2, one line``   the check refused it: exit code 2 and exactly one line on stderr;
``valid``              the check accepted it and the short run completed;
``other``              anything else: a traceback, another exit code, several lines, a line over
                       :data:`MAX_LINE_CHARS`, or a run that failed after the check accepted the file.

The mutations draw from a ``random.Random``-like source, so the same code serves this command
(seeded: the same files for the same ``--seed``) and the property-based test (``tests/fuzz``, where
hypothesis supplies the source and shrinks a failing file).

``hil fuzz-files --count 300 [--seed 0] [--kind scenario ...] [--out report.json]``
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import datetime
import io
import json
import math
import random
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import yaml

import controller.__main__ as controller_cli
import emulator.__main__ as emulator_cli

from .inprocess import run_in_process
from .nodes import RunError, RunSpec

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "case1.yaml"
KINDS = ("scenario", "engine", "engine-numbers", "ecu", "controller", "model")
ENDINGS = ("exit 2, one line", "valid", "other")
RUN_S = 0.2  #: simulated seconds of the run of an accepted file
#: an error line longer than this ends as "other" (the longest list of allowed keys is about 600)
MAX_LINE_CHARS = 1000

#: Values a mutation puts in place of another (types, limits, non-finite numbers, hostile strings).
ODD_VALUES: tuple[Any, ...] = (
    None, True, False, 0, -1, 1, 2, 1.5, -0.1, 1e-300, 1e308, -1e308, math.nan, math.inf, -math.inf,
    2**63 - 1, -(2**63), "", " ", "x", "1.5", "nan", "COMBUSTION", "\u00e9t\u00e9", "a\nb", "x" * 5000,
    [], {}, [1.5], ["COMBUSTION"], {"a": 1}, datetime.date(2026, 1, 1), b"\x00\xff",
)  # fmt: skip
SPECIAL_TEXT = ("&a ", "*a", "*", "&", "!!python/object:os.system ", "!!float ", "{", "}", "[", "]", ": ",
                "- ", "\t", "%YAML 1.1\n", "---\n", "...\n", "? ", "|", ">", "'", '"', "#", "<<: *a\n",
                "\ufeff", "\r\n", "\u2028", "\x85", "\x00")  # fmt: skip
BYTES = (b"\xe9", b"\xff", b"\xfe\xff", b"\x00", b"\xc3", b"\xed\xa0\x80", b"\x80")


@dataclass(frozen=True)
class Outcome:
    """How one mutated file ended (see the module docstring)."""

    kind: str
    ending: str
    exit_code: int | None
    stderr_lines: int
    seconds: float
    detail: str  #: the error line, or what went wrong


def base_document(kind: str) -> Any:
    """The valid file a kind's mutations start from, parsed."""
    if kind == "scenario":
        return yaml.safe_load(SCENARIO.read_text(encoding="utf-8")) | {
            "noise": {"ca50_ccv_std": 0.1, "ca50_meas_std": 0.1}, "bias": {"pim_bar": 0.01, "tim_K": 0.5},
            "faults": [{"type": "drop", "message": "COMBUSTION", "probability": 0.5, "start_s": 0.1},
                       {"type": "signal", "message": "AIRPATH", "signal": "IntakeManifoldPressure",
                        "bias": 1.0}],
        }  # fmt: skip
    if kind in ("engine", "engine-numbers"):
        return yaml.safe_load((ROOT / "engines" / "maxxforce13.yaml").read_text(encoding="utf-8"))
    if kind == "ecu":
        return {"base": str(ROOT / "engines" / "maxxforce13.yaml"), "name": "fuzz-ecu", "ecu": {
            "controller_address": 39, "soi_window_cad": [-20.0, 5.0], "soi_rate_cad_per_cycle": 5.0,
            "cmd_timeout_cycles": 3, "latch_advance_cad": 25.0, "command_horizon_cycles": 2,
            "lockstep_wait_s": 1.0, "base_soi_cad": [[-8.0, -6.0], [-7.0, -5.0]],
            "base_map_speed_rpm": [1000.0, 1600.0], "base_map_boost_bar": [1.2, 2.5]}}  # fmt: skip
    if kind == "controller":
        return {"law": "adaptive", "soi_window_cad": [-12.0, 2.0], "soi_rate_cad_per_cycle": 2.0,
                "observer_gain": 0.3, "x_r_mean": 0.0642, "pid": {"kp": 0.05, "ki": 0.1, "kd": 0.0},
                "ca50_ref_default_cad": 8.0, "ca50_timeout_cycles": 3, "sensor_timeout_s": 0.5,
                "source_address": 39, "base_soi_cad": -6.0, "firing_order": [1, 5, 3, 6, 2, 4],
                "model_file": str(ROOT / "controller" / "models" / "default.yaml")}  # fmt: skip
    if kind == "model":
        return yaml.safe_load((ROOT / "controller" / "models" / "default.yaml").read_text(encoding="utf-8"))
    raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")


# -- mutations ----------------------------------------------------------------------------------------


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path in a parsed document (the root is ``()``)."""
    out = [prefix]
    if isinstance(node, dict):
        for key, value in node.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out += _paths(value, (*prefix, index))
    return out


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    _get(doc, path[:-1])[path[-1]] = value
    return doc


def _odd_number(rng: Any, value: Any) -> Any:
    """A number near, far from, or of another type than ``value``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return rng.choice(ODD_VALUES)
    how = rng.randrange(10)
    if how >= 7:  # near the valid value: often still valid, so the plant and the laws get to run on it
        near = value * rng.uniform(0.5, 1.5)
        return round(near) if isinstance(value, int) else near
    if how == 0:
        return value * rng.choice((-1.0, 0.0, 0.5, 2.0, 10.0, 1e6, -1e6))
    if how == 1:
        return value + rng.choice((-1, 1, 0.5, -0.001, 0.001))
    if how == 2:
        return float(value) if isinstance(value, int) else int(value)
    if how == 3:
        return str(value)
    if how == 4:
        return [value]
    if how == 5:
        return rng.uniform(-1e4, 1e4)
    return rng.choice(ODD_VALUES)


def _mutate_tree(doc: Any, rng: Any) -> Any:
    """One structural mutation at a random place: a value, a key, a list, a nesting."""
    path = rng.choice(_paths(doc))
    node = _get(doc, path)
    how = rng.randrange(11)
    if how <= 4:  # the most common: another value
        return _set(doc, path, _odd_number(rng, node))
    if how == 3 and path:  # delete a key or an item
        del _get(doc, path[:-1])[path[-1]]
        return doc
    if how == 4 and isinstance(node, dict):  # an unknown key, or a misspelt one
        keys = list(node)
        if keys and rng.random() < 0.5:
            key = rng.choice(keys)
            node[key.upper() if isinstance(key, str) and rng.random() < 0.5 else f"{key}_"] = node.pop(key)
        else:
            node[rng.choice(("extra", "", "1", "a\nb", "x" * 200, 7, None))] = rng.choice(ODD_VALUES)
        return doc
    if how == 5 and isinstance(node, list):  # change a list's length
        if node and rng.random() < 0.5:
            del node[rng.randrange(len(node))]
        else:
            node.append(copy.deepcopy(node[-1]) if node else rng.choice(ODD_VALUES))
        return doc
    if how == 6:  # nest the value (the loader's depth limit is 32)
        for _ in range(rng.randrange(1, 20)):
            node = [node] if rng.random() < 0.5 else {"a": node}
        return _set(doc, path, node)
    if how in (7, 8) and isinstance(node, list | dict) and node:  # replace a container by its content
        return _set(doc, path, rng.choice(list(node.values()) if isinstance(node, dict) else node))
    return _set(doc, path, rng.choice(ODD_VALUES))


def _dump(doc: Any) -> bytes:
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=1000).encode("utf-8")


def _mutate_bytes(data: bytes, rng: Any) -> bytes:
    """One mutation of the file's text or bytes: characters, spans, bombs, deep nesting, encodings."""
    at = rng.randrange(len(data) + 1)
    how = rng.randrange(9)
    if how == 0:
        return data[:at] + rng.choice(BYTES) + data[at:]
    if how == 1:
        return data[:at] + rng.choice(SPECIAL_TEXT).encode("utf-8") + data[at:]
    if how == 2:  # delete a span
        return data[:at] + data[at + rng.randrange(1, 40) :]
    if how == 3:  # repeat a span
        span = data[at : at + rng.randrange(1, 80)]
        return data[:at] + span * rng.randrange(2, 50) + data[at:]
    if how == 4:  # truncate
        return data[:at]
    if how == 5:  # an alias bomb in front of (and used by) the file
        levels = rng.randrange(3, 10)
        bomb = ['b0: &b0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
        bomb += [f"b{i}: &b{i} [{', '.join([f'*b{i - 1}'] * 9)}]" for i in range(1, levels)]
        return ("\n".join(bomb) + "\n").encode() + data.replace(b": ", f": *b{levels - 1} #".encode(), 1)
    if how == 6:  # nesting far beyond the limit
        depth = rng.randrange(30, 2000)
        return data + b"deep: " + b"[" * depth + b"]" * depth + b"\n"
    if how == 7:  # another encoding
        return data.decode("utf-8", "replace").encode(rng.choice(("utf-16", "latin-1", "utf-32")), "replace")
    return data.replace(b"\n", rng.choice((b"\r\n", b"\r", b"\n\n", b"\n  ")))


def mutate_numbers(doc: Any, rng: Any) -> bytes:
    """A copy of ``doc`` with 1-5 of its numbers scaled by 0.5..1.5 (integers rounded), as file bytes:
    mostly values inside their ranges, the plant's own limits are what these try."""
    doc = copy.deepcopy(doc)
    numbers = [p for p in _paths(doc) if type(_get(doc, p)) in (int, float)]
    for _ in range(rng.randrange(1, 6)):
        path = rng.choice(numbers)
        value = _get(doc, path)
        near = value * rng.uniform(0.5, 1.5)
        _set(doc, path, round(near) if isinstance(value, int) else near)
    return _dump(doc)


def mutate_file(kind: str, doc: Any, rng: Any) -> bytes:
    """The mutation of a kind: :func:`mutate_numbers` for ``engine-numbers``, else :func:`mutate`."""
    return mutate_numbers(doc, rng) if kind == "engine-numbers" else mutate(doc, rng)


def mutate(doc: Any, rng: Any) -> bytes:
    """A mutated copy of ``doc`` as file bytes: 1-2 structural mutations, and in one case of four one
    mutation of the bytes too. ``rng``: ``random.Random`` or anything with its ``randrange``,
    ``random``, ``uniform`` and ``choice``."""
    doc = copy.deepcopy(doc)
    for _ in range(rng.randrange(1, 3)):
        doc = _mutate_tree(doc, rng)
    try:
        data = _dump(doc)
    except (yaml.YAMLError, RecursionError, ValueError):
        data = _dump({"unrepresentable": str(type(doc))})
    if rng.random() < 1 / 4:
        data = _mutate_bytes(data, rng)
    return data


# -- running one file ------------------------------------------------------------------------------------


def _argv_and_spec(kind: str, path: Path, out: Path) -> tuple[Callable[[list[str]], int], list[str], RunSpec]:
    """The node's ``main``, its ``--check`` command line for ``path``, and the short run with the file."""
    run = {"scenario": SCENARIO, "law": "adaptive", "out": out, "duration_s": RUN_S}
    node_args = ["--scenario", str(SCENARIO), "--mode", "lockstep"]
    if kind == "scenario":
        argv = ["--scenario", str(path), "--mode", "lockstep", "--check"]
        return emulator_cli.main, argv, RunSpec(**run | {"scenario": path})
    if kind in ("engine", "engine-numbers", "ecu"):
        argv = [*node_args, "--engine", str(path), "--check"]
        return emulator_cli.main, argv, RunSpec(**run, engine_file=str(path))
    if kind == "controller":
        argv = ["--config", str(path), "--check"]
        return controller_cli.main, argv, RunSpec(**run, controller_config=str(path))
    return controller_cli.main, ["--model", str(path), "--check"], RunSpec(**run, model_file=str(path))


def check_file(kind: str, path: Path, workdir: Path) -> Outcome:
    """Give ``path`` to its node's check, in process, and run it briefly when the check accepts it."""
    main, argv, spec = _argv_and_spec(kind, path, workdir / "run")
    spec.out.mkdir(parents=True, exist_ok=True)
    err = io.StringIO()
    start = time.perf_counter()

    def ended(ending: str, code: int | None, lines: int, detail: str) -> Outcome:
        return Outcome(kind, ending, code, lines, time.perf_counter() - start, detail[:300])

    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
    except BaseException as exc:  # a traceback is what this looks for  # noqa: BLE001
        return ended("other", None, 0, f"{type(exc).__name__}: {exc}")
    lines = err.getvalue().splitlines()
    detail = lines[0] if len(lines) == 1 else f"{len(lines)} lines: {err.getvalue()[:300]!r}"
    if code == 2:
        ok = len(lines) == 1 and len(lines[0]) <= MAX_LINE_CHARS and lines[0].startswith("error: ")
        return ended(ENDINGS[0] if ok else "other", code, len(lines), detail)
    if code != 0:
        return ended("other", code, len(lines), detail)
    try:
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            run_in_process(spec)
    except RunError as exc:
        return ended("other", exc.exit_code, 1, f"run failed: {exc}")
    except Exception as exc:  # noqa: BLE001
        return ended("other", None, 0, f"run: {type(exc).__name__}: {exc}")
    return ended("valid", 0, len(lines), "")


def fuzz(
    count: int, seed: int = 0, kinds: Sequence[str] = KINDS, progress: Any = None, verbose: Any = None
) -> dict[str, Any]:
    """``count`` mutated files spread over ``kinds`` (seeded), each checked by :func:`check_file`.

    :returns: ``{"count", "seed", "by_kind": {kind: {ending: n}}, "total": {ending: n},
        "slowest_s", "other": [Outcome, ...]}``.
    """
    rng = random.Random(seed)
    bases = {kind: base_document(kind) for kind in kinds}
    by_kind: dict[str, Counter[str]] = {kind: Counter() for kind in kinds}
    others: list[dict[str, Any]] = []
    slowest = 0.0
    with tempfile.TemporaryDirectory(prefix="hil-fuzz-") as tmp:
        work = Path(tmp)
        for index in range(count):
            kind = kinds[index % len(kinds)]
            path = work / f"{kind}.yaml"
            path.write_bytes(mutate_file(kind, bases[kind], rng))
            outcome = check_file(kind, path, work)
            by_kind[kind][outcome.ending] += 1
            slowest = max(slowest, outcome.seconds)
            if outcome.ending == "other":
                text = path.read_bytes()[:2000].decode("utf-8", "replace")
                others.append(asdict(outcome) | {"file": text})
            if verbose is not None:
                verbose.write(f"{kind}: {outcome.ending}: {outcome.seconds:.2f} s: {outcome.detail[:200]}\n")
            if progress is not None:
                progress.write(f"\rfuzz-files: {index + 1}/{count}")
                progress.flush()
    if progress is not None:
        progress.write("\n")
    total = Counter[str]()
    for counts in by_kind.values():
        total.update(counts)
    counts = {kind: {ending: n[ending] for ending in ENDINGS} for kind, n in by_kind.items()}
    return {"count": count, "seed": seed, "by_kind": counts, "total": {e: total[e] for e in ENDINGS},
            "slowest_s": round(slowest, 3), "other": others}  # fmt: skip


def format_report(doc: dict[str, Any]) -> str:
    """The report as a Markdown table: one row per kind, then the total."""
    rows = ["| file kind | tried | " + " | ".join(ENDINGS) + " |", "|---|---|" + "---|" * len(ENDINGS)]
    for kind, counts in [*doc["by_kind"].items(), ("all", doc["total"])]:
        cells = " | ".join(str(counts[e]) for e in ENDINGS)
        rows.append(f"| {kind} | {sum(counts.values())} | {cells} |")
    rows.append(f"\nseed {doc['seed']}, slowest file {doc['slowest_s']:.2f} s (check and {RUN_S:g} s run)")
    rows += [f"other: {o['kind']}: {o['detail']}" for o in doc["other"][:10]]
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None, prog: str = "hil fuzz-files") -> int:
    """``hil fuzz-files``: prints the table (and writes ``--out`` JSON); exit 1 when a file ended "other"."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=300, help="mutated files to try (default 300)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kind", action="append", choices=KINDS, help="only these kinds (repeatable)")
    parser.add_argument("--out", metavar="FILE.json", help="write the report as JSON")
    parser.add_argument("--verbose", action="store_true", help="one line per file on stderr")
    args = parser.parse_args(argv)
    if args.count < 1:
        parser.error("--count: expected >= 1")
    kinds = tuple(args.kind or KINDS)
    shown = {"verbose": sys.stderr} if args.verbose else {"progress": sys.stderr}
    doc = fuzz(args.count, args.seed, kinds, **shown)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    sys.stdout.write(format_report(doc) + "\n")
    return 1 if doc["total"]["other"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
