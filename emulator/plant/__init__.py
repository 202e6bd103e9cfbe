"""Maxxforce 13 plant model: pure computation (no CAN, clocks, logging or I/O beyond its configuration)."""

from .config import EngineConfig, load_engine_config
from .engine import CombustionResult, CylinderTruth, Engine, NoiseConfig, SensorBias, Sensors, Targets
from .errors import PlantConfigError, PlantError, PlantInputError, PlantStateError

__all__ = [
    "CombustionResult", "CylinderTruth", "Engine", "EngineConfig", "NoiseConfig", "PlantConfigError",
    "PlantError", "PlantInputError", "PlantStateError", "SensorBias", "Sensors", "Targets",
    "load_engine_config",
]
