"""Coefficients of the control-oriented model: their units and the per-cylinder and shared sets.

Data only (frozen dataclasses); the equations are in :mod:`controller.model`, reading and writing
the coefficient file in :mod:`controller.model_file`. This module imports neither ``emulator`` nor
any CAN library.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CYLINDERS", "CombustionCoefficients", "ControlModel", "CylinderCoefficients", "ModelUnits"]

#: Cylinder numbers (1-based, as in the paper's Tables 3-4).
CYLINDERS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)

_PRESSURE_PER_BAR = {"bar": 1.0, "kPa": 100.0, "Pa": 1.0e5}
_SPEED_PER_RPM = {"rpm": 1.0}
_TEMPERATURE_UNITS = ("K",)
_EGR_PER_FRACTION = {"fraction": 1.0, "percent": 100.0}


@dataclass(frozen=True)
class ModelUnits:
    """Units the coefficients of a model file assume.

    Parameters
    ----------
    pressure : {"bar", "kPa", "Pa"}
        Unit of P_im, P_IVC and P_SOI inside Eqs. (3), (4), (15).
    speed : {"rpm"}
        Unit of N inside Eqs. (3), (4), (17).
    temperature : {"K"}
        Unit of T_im, T_IVC, T_SOI (absolute temperature only).
    egr : {"percent", "fraction"}
        Unit of EGR inside Eqs. (3) and (15).
    """

    pressure: str = "bar"
    speed: str = "rpm"
    temperature: str = "K"
    egr: str = "percent"

    def __post_init__(self) -> None:
        checks = (
            ("pressure", self.pressure, tuple(_PRESSURE_PER_BAR)),
            ("speed", self.speed, tuple(_SPEED_PER_RPM)),
            ("temperature", self.temperature, _TEMPERATURE_UNITS),
            ("egr", self.egr, tuple(_EGR_PER_FRACTION)),
        )
        for name, value, allowed in checks:
            if value not in allowed:
                raise ValueError(f"Expected units.{name} in {list(allowed)}, but got {value!r}")

    def pressure_from_bar(self, p_bar: float) -> float:
        """Convert a pressure in bar to the file's pressure unit."""
        return p_bar * _PRESSURE_PER_BAR[self.pressure]

    def pressure_to_bar(self, p: float) -> float:
        """Convert a pressure in the file's unit to bar."""
        return p / _PRESSURE_PER_BAR[self.pressure]

    def speed_from_rpm(self, n_rpm: float) -> float:
        """Convert a speed in rpm to the file's speed unit."""
        return n_rpm * _SPEED_PER_RPM[self.speed]

    def egr_from_fraction(self, egr: float) -> float:
        """Convert an EGR fraction (0..1) to the file's EGR unit."""
        return egr * _EGR_PER_FRACTION[self.egr]


@dataclass(frozen=True)
class CylinderCoefficients:
    """Per-cylinder intake-gas coefficients: c1..c7 of Eq. (3) (Table 3), c8, c9 of Eq. (4) (Table 4)."""

    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    c7: float
    c8: float
    c9: float


@dataclass(frozen=True)
class CombustionCoefficients:
    """Shared CA50 coefficients of Eqs. (13)-(18), (35) (Table 5) and the polytropic exponent ``kc``."""

    c10: float
    c11: float
    c12: float
    c13: float
    c14: float
    c16: float
    c17: float
    c18: float
    kc: float


@dataclass(frozen=True)
class ControlModel:
    """Complete control-oriented model: units, six cylinders' coefficients, shared coefficients.

    Parameters
    ----------
    units : ModelUnits
        Units the coefficients assume.
    cylinders : tuple of CylinderCoefficients, length 6
        Index 0 is cylinder 1.
    combustion : CombustionCoefficients
        Shared coefficients.
    source : str
        Where the coefficients came from (file path or ``"<code>"``).
    description : str
        Free text from the file (provenance).
    """

    units: ModelUnits
    cylinders: tuple[CylinderCoefficients, ...]
    combustion: CombustionCoefficients
    source: str = "<code>"
    description: str = ""

    def __post_init__(self) -> None:
        if len(self.cylinders) != len(CYLINDERS):
            raise ValueError(f"Expected {len(CYLINDERS)} cylinders, but got {len(self.cylinders)}")

    def cylinder(self, cylinder: int) -> CylinderCoefficients:
        """Coefficients of ``cylinder`` (1..6)."""
        if cylinder not in CYLINDERS:
            raise ValueError(f"Expected cylinder in 1..6, but got {cylinder!r}")
        return self.cylinders[cylinder - 1]
