"""The engine configuration file: the plant's parameters plus the ECU's ``ecu:`` section.

``--engine FILE`` takes a copy of ``emulator/plant/maxxforce13.yaml`` (every plant key is required,
unknown keys are errors) with an optional ``ecu:`` mapping (see :class:`emulator.ecu.EcuConfig`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from common.yamlfile import parse_yaml, read_yaml

from .ecu import EcuConfig, EcuConfigError, parse_ecu_config
from .plant import EngineConfig
from .plant.config import parse_engine_config
from .plant.errors import PlantConfigError


class EngineFileError(ValueError):
    """The engine file cannot be used; the text names the file and the key."""


def load_engine_file(path: str | Path | None = None) -> tuple[EngineConfig, EcuConfig]:
    """Read the plant configuration and the ECU settings from one YAML file (shipped one if ``None``).

    :raises EngineFileError: missing file, bad YAML, or a bad key (message names file and key).
    """
    if path is None:
        source = "emulator/plant/maxxforce13.yaml"
        text = resources.files("emulator.plant").joinpath("maxxforce13.yaml").read_text(encoding="utf-8")
        data = parse_yaml(text, source, EngineFileError)
    else:
        source = str(path)
        data = read_yaml(path, "engine file", EngineFileError)
    if not isinstance(data, dict):
        raise EngineFileError(f"{source}: expected a YAML mapping")
    data = dict(data)
    try:
        ecu = parse_ecu_config(data.pop("ecu", None), source)
        plant = parse_engine_config(data)
    except EcuConfigError as exc:
        raise EngineFileError(str(exc)) from None
    except PlantConfigError as exc:
        raise EngineFileError(f"{source}: {exc}") from None
    return plant, ecu
