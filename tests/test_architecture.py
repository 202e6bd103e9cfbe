"""Architecture rules, checked on every module of every package (imports resolved, relative ones too).

- The two nodes (``emulator``, ``controller``) never import each other, nor the bench.
- Only ``bench`` imports both nodes (``benchmarks/`` scripts may use one node each).
- ``dbc`` (the bus contract) imports neither node, nor ``transport`` nor ``bench``.
- ``transport`` and ``common`` import no node and not the bench.
- ``j1939`` (the node-agnostic J1939 services) imports only ``dbc`` and ``common``.
- The plant (``emulator/plant``) imports nothing of the bus or the clock: no ``can``, ``cantools``,
  ``dbc``, ``transport``, ``time``, ``socket``, ``threading``, ``logging``, ``asyncio``,
  ``subprocess``, and no other part of the emulator.
- The controller never reads SIM_TRUTH (simulation-only truth): it is not one of its inputs and no
  controller code names it, its frame or its PGN.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NODES = {"emulator", "controller"}

#: Every first-party package and the first-party packages it may import (besides itself).
ALLOWED: dict[str, set[str]] = {
    "common": set(),
    "dbc": {"common"},
    "j1939": {"common", "dbc"},
    "transport": {"common"},
    "engines": {"common"},
    "emulator": {"common", "dbc", "j1939", "transport", "engines"},
    "controller": {"common", "dbc", "j1939", "transport"},
    "bench": {"common", "dbc", "j1939", "transport", "engines", "emulator", "controller"},
}
NOT_PRODUCT = {"tests"}
FORBIDDEN_IN_PLANT = {
    "can", "cantools", "dbc", "transport", "time", "socket", "threading", "logging", "asyncio", "subprocess",
}  # fmt: skip


def packages() -> list[str]:
    """The repository's top-level packages (directories with an ``__init__.py``)."""
    return sorted(p.parent.name for p in ROOT.glob("*/__init__.py"))


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """Absolute names of every module ``path`` imports, anywhere in the file (relative imports
    resolved against the module's package; ``from X import y`` gives ``X`` and ``X.y``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _ids(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _top(names: set[str]) -> set[str]:
    return {n.split(".")[0] for n in names}


PRODUCT_MODULES = [p for pkg in packages() if pkg not in NOT_PRODUCT for p in modules(pkg)]


def test_every_package_has_a_rule() -> None:
    assert set(packages()) - NOT_PRODUCT == set(ALLOWED)


def test_the_rules_see_relative_imports() -> None:
    names = imports(ROOT / "emulator" / "__main__.py")
    assert {"emulator.node", "emulator.plant", "emulator.plant.errors"} <= names


@pytest.mark.parametrize("path", PRODUCT_MODULES, ids=_ids)
def test_a_package_imports_only_the_packages_below_it(path: Path) -> None:
    package = module_name(path).split(".")[0]
    first_party = _top(imports(path)) & set(packages())
    assert first_party - {package} <= ALLOWED[package]


@pytest.mark.parametrize("path", modules("emulator") + modules("controller"), ids=_ids)
def test_the_nodes_never_import_each_other_nor_the_bench(path: Path) -> None:
    own = module_name(path).split(".")[0]
    assert not _top(imports(path)) & ({"bench"} | NODES - {own})


@pytest.mark.parametrize(
    "path", [p for p in PRODUCT_MODULES if module_name(p).split(".")[0] != "bench"]
    + sorted((ROOT / "benchmarks").glob("*.py")), ids=_ids,
)  # fmt: skip
def test_only_the_bench_imports_both_nodes(path: Path) -> None:
    assert not NODES <= _top(imports(path))


@pytest.mark.parametrize("path", modules("dbc"), ids=_ids)
def test_the_bus_contract_imports_no_node_transport_or_bench(path: Path) -> None:
    assert not _top(imports(path)) & (NODES | {"transport", "bench"})


@pytest.mark.parametrize("path", modules("transport") + modules("common"), ids=_ids)
def test_transport_and_common_import_no_node(path: Path) -> None:
    assert not _top(imports(path)) & (NODES | {"bench"})


@pytest.mark.parametrize("path", modules("emulator/plant"), ids=_ids)
def test_the_plant_is_pure_computation(path: Path) -> None:
    names = imports(path)
    assert not _top(names) & FORBIDDEN_IN_PLANT
    outside = {n for n in names if n.startswith("emulator.") and not n.startswith("emulator.plant")}
    assert not outside


def test_sim_truth_is_not_a_controller_input() -> None:
    from controller.node import INPUTS

    assert "SIM_TRUTH" not in INPUTS


def _code_constants(path: Path) -> list[object]:
    """Every constant of the module's code; docstrings left out (they may explain the rule)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and id(n) not in docstrings]


@pytest.mark.parametrize("path", modules("controller"), ids=_ids)
def test_no_controller_code_names_sim_truth(path: Path, codec) -> None:
    spec = codec.spec("SIM_TRUTH")
    frame_id, pgn = spec.frame_id, spec.pgn
    for value in _code_constants(path):
        assert not (isinstance(value, str) and "SIM_TRUTH" in value), value
        is_int = isinstance(value, int) and not isinstance(value, bool)
        assert not (is_int and value in {frame_id, pgn}), value


MAX_MODULE_LINES = 500


@pytest.mark.parametrize(
    "path", [m for p in packages() if p not in NOT_PRODUCT for m in modules(p)], ids=_ids
)
def test_no_product_module_is_over_500_lines(path: Path) -> None:
    assert len(path.read_text(encoding="utf-8").splitlines()) <= MAX_MODULE_LINES
