"""Engine files: shipped engines by name, variants as a base plus what differs, one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

import engines
from emulator.config import EngineFileError, load_engine_file


def test_the_default_engine_is_the_shipped_maxxforce13_file() -> None:
    assert engines.resolve(None) == engines.ENGINES_DIR / "maxxforce13.yaml"
    assert engines.names()[0] == "maxxforce13"


def test_a_shipped_engine_is_found_by_its_name() -> None:
    for name in engines.names():
        plant, _ = load_engine_file(name)
        assert plant.name == name


def test_an_unknown_engine_name_is_one_line_naming_the_shipped_ones() -> None:
    with pytest.raises(EngineFileError, match=r"^nosuch: no such engine; shipped engines: maxxforce13"):
        engines.resolve("nosuch")


def test_a_variant_changes_only_what_it_states(tmp_path: Path) -> None:
    variant = tmp_path / "hot.yaml"
    variant.write_text("base: maxxforce13\nname: hot\ngeometry: {compression_ratio: 16.0}\n")
    base, _ = load_engine_file(None)
    plant, _ = load_engine_file(variant)
    assert plant.name == "hot" and plant.geometry.compression_ratio == 16.0
    assert plant.geometry.bore_m == base.geometry.bore_m and plant.airpath == base.airpath


def test_a_variant_may_name_its_base_by_a_relative_path(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("base: maxxforce13\nname: a\ngeometry: {compression_ratio: 16.5}\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\nname: b\n")
    plant, _ = load_engine_file(tmp_path / "b.yaml")
    assert plant.name == "b" and plant.geometry.compression_ratio == 16.5


def test_a_misspelled_key_in_a_variant_is_rejected_by_the_plant_loader(tmp_path: Path) -> None:
    variant = tmp_path / "typo.yaml"
    variant.write_text("base: maxxforce13\ngeometry: {compresion_ratio: 16.0}\n")
    with pytest.raises(EngineFileError, match=r"typo.yaml: .*compresion_ratio"):
        load_engine_file(variant)


def test_a_cycle_of_bases_is_an_error_not_a_hang(tmp_path: Path) -> None:
    (tmp_path / "x.yaml").write_text("base: y.yaml\n")
    (tmp_path / "y.yaml").write_text("base: x.yaml\n")
    with pytest.raises(EngineFileError, match="levels of bases"):
        load_engine_file(tmp_path / "x.yaml")


def test_a_base_that_is_not_a_name_is_an_error(tmp_path: Path) -> None:
    variant = tmp_path / "v.yaml"
    variant.write_text("base: [1, 2]\n")
    with pytest.raises(EngineFileError, match=r"v.yaml: base: expected"):
        load_engine_file(variant)
