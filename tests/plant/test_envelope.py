"""The operating envelope is the engine file's (``envelope:``): targets and SOI outside it are refused
with one line naming the input and the engine's range; a variant may narrow it."""

from __future__ import annotations

from pathlib import Path

import pytest

from emulator.config import EngineFileError, load_engine_file
from emulator.plant import Engine, Targets
from emulator.plant.errors import PlantInputError


def _variant(tmp_path: Path, envelope: str) -> Path:
    path = tmp_path / "narrow.yaml"
    path.write_text(f"base: maxxforce13\nname: narrow\nenvelope:\n{envelope}")
    return path


def test_the_default_engine_runs_at_its_rated_2100_rpm() -> None:
    plant, _ = load_engine_file()
    assert plant.envelope.speed_rpm == (500.0, 2100.0)
    Engine(plant).set_targets(Targets(speed_rpm=2100.0))


def test_a_variant_with_a_lower_rated_speed_refuses_2000_rpm_naming_its_range(tmp_path: Path) -> None:
    plant, _ = load_engine_file(_variant(tmp_path, "  speed_rpm: [500.0, 1800.0]\n"))
    with pytest.raises(PlantInputError, match=r"speed_rpm: expected 500..1800 rpm, got 2000"):
        Engine(plant).set_targets(Targets(speed_rpm=2000.0))


def test_a_soi_outside_the_engine_files_window_is_refused(tmp_path: Path) -> None:
    plant, _ = load_engine_file(_variant(tmp_path, "  soi_cad: [-20.0, 5.0]\n"))
    with pytest.raises(PlantInputError, match=r"soi_cad: expected -20..5 CAD aTDC"):
        Engine(plant).combust(1, -25.0)


def test_an_envelope_pair_with_lo_above_hi_is_one_line_naming_the_key(tmp_path: Path) -> None:
    with pytest.raises(EngineFileError, match=r"envelope\.phi: expected \[lo, hi\] with lo < hi") as err:
        load_engine_file(_variant(tmp_path, "  phi: [0.9, 0.3]\n"))
    assert "\n" not in str(err.value)
