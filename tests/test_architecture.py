"""Architecture rules: the two nodes never import each other; the plant is pure computation."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("path", _modules("controller"), ids=lambda p: str(p.relative_to(ROOT)))
def test_controller_never_imports_the_emulator(path: Path) -> None:
    assert not {n for n in _imports(path) if n == "emulator" or n.startswith("emulator.")}


@pytest.mark.parametrize("path", _modules("emulator"), ids=lambda p: str(p.relative_to(ROOT)))
def test_emulator_never_imports_the_controller(path: Path) -> None:
    assert not {n for n in _imports(path) if n == "controller" or n.startswith("controller.")}


@pytest.mark.parametrize("path", _modules("dbc"), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_shared_codec_imports_neither_node(path: Path) -> None:
    assert not {n for n in _imports(path) if n.split(".")[0] in {"emulator", "controller"}}


FORBIDDEN_IN_PLANT = {
    "can",
    "cantools",
    "time",
    "logging",
    "socket",
    "threading",
    "dbc",
    "asyncio",
    "subprocess",
}


@pytest.mark.parametrize("path", _modules("emulator/plant"), ids=lambda p: str(p.relative_to(ROOT)))
def test_plant_is_pure_computation(path: Path) -> None:
    assert not {n for n in _imports(path) if n.split(".")[0] in FORBIDDEN_IN_PLANT}


def test_controller_never_reads_sim_truth() -> None:
    source = (ROOT / "controller" / "node.py").read_text(encoding="utf-8")
    assert "SIM_TRUTH" not in source.split("INPUTS = frozenset(")[1].split(")")[0]
