"""controller.model_file: the model file is written by the same module that reads it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from controller import model as M
from controller.model_file import format_model, load_model, write_model

DEFAULT = M.MODELS_DIR / "default.yaml"


def _header_lines(path: Path) -> list[str]:
    return [line[2:] for line in path.read_text(encoding="utf-8").splitlines() if line.startswith("# ")]


def test_writing_the_shipped_default_model_gives_its_bytes(tmp_path: Path) -> None:
    model = load_model(DEFAULT)
    out = write_model(tmp_path / "m.yaml", model, header=_header_lines(DEFAULT))
    assert out.read_bytes() == DEFAULT.read_bytes()


def test_written_model_reads_back_to_ten_significant_digits(tmp_path: Path) -> None:
    paper = load_model(M.MODELS_DIR / "paper.yaml")
    c1 = replace(paper.cylinders[0], c3=-12.123456789123)
    model = replace(paper, cylinders=(c1, *paper.cylinders[1:]), description='quoted "text"')
    back = load_model(write_model(tmp_path / "m.yaml", model))
    assert back.units == model.units and back.description == model.description
    assert back.cylinders[0].c3 == pytest.approx(-12.123456789123, rel=1e-9)
    assert back.cylinders[1:] == model.cylinders[1:] and back.combustion == model.combustion


def test_header_lines_are_comments(tmp_path: Path) -> None:
    text = format_model(load_model(DEFAULT), header=["first", "  indented", ""])
    assert text.splitlines()[:3] == ["# first", "#   indented", "#"]


def test_header_line_with_a_newline_is_refused() -> None:
    with pytest.raises(ValueError, match="header"):
        format_model(load_model(DEFAULT), header=["two\nlines"])


def test_non_finite_coefficient_is_refused() -> None:
    model = load_model(DEFAULT)
    bad = replace(model, combustion=replace(model.combustion, kc=float("nan")))
    with pytest.raises(ValueError, match="finite"):
        format_model(bad)
