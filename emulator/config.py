"""The engine configuration file: the plant's parameters plus the ECU's ``ecu:`` section.

``--engine NAME|FILE`` takes a shipped engine's name (``engines/``: the default ``maxxforce13`` and
its variants) or a file: a complete engine file (every plant key is required, unknown keys are
errors) or a variant that names a ``base`` and states what differs (see :mod:`engines`), with an
optional ``ecu:`` mapping (see :class:`emulator.ecu.EcuConfig`).
"""

from __future__ import annotations

from pathlib import Path

from engines import EngineFileError, read_engine_data

from .ecu import EcuConfig, EcuConfigError, parse_ecu_config
from .plant import EngineConfig
from .plant.config import parse_engine_config
from .plant.errors import PlantConfigError

__all__ = ["EngineFileError", "load_engine_file"]


def load_engine_file(engine: str | Path | None = None) -> tuple[EngineConfig, EcuConfig]:
    """Read the plant configuration and the ECU settings of an engine (the default if ``None``).

    :param engine: a shipped engine's name or a path to an engine file.
    :raises EngineFileError: missing file, bad YAML, or a bad key (message names file and key).
    """
    source, data = read_engine_data(engine)
    try:
        ecu = parse_ecu_config(data.pop("ecu", None), source)
        plant = parse_engine_config(data)
    except EcuConfigError as exc:
        raise EngineFileError(str(exc)) from None
    except PlantConfigError as exc:
        raise EngineFileError(f"{source}: {exc}") from None
    return plant, ecu
