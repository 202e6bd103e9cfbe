"""Coefficients of the control-oriented model: their units and the per-cylinder and shared sets.

Data only (frozen dataclasses, with the model file's rules next to the fields in the style of
:mod:`common.config`); the equations are in :mod:`controller.model`, reading and writing the
coefficient file in :mod:`controller.model_file`. This module imports neither ``emulator`` nor any
CAN library.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from common.config import Invalid, check, param
from common.text import excerpt

__all__ = ["CYLINDERS", "CombustionCoefficients", "ControlModel", "CylinderCoefficients", "ModelUnits"]

#: Cylinder numbers (1-based, as in the paper's Tables 3-4).
CYLINDERS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)

_PRESSURE_PER_BAR = {"bar": 1.0, "kPa": 100.0, "Pa": 1.0e5}
_SPEED_PER_RPM = {"rpm": 1.0}
_TEMPERATURE_UNITS = ("K",)
_EGR_PER_FRACTION = {"fraction": 1.0, "percent": 100.0}
_UNITS = {"pressure": tuple(_PRESSURE_PER_BAR), "speed": tuple(_SPEED_PER_RPM),
          "temperature": _TEMPERATURE_UNITS, "egr": tuple(_EGR_PER_FRACTION)}  # fmt: skip
#: What a coefficient must be in a model file (PyYAML reads ``1e-5`` without a dot as a string).
_NUMBER = "a finite number (YAML 1.1 floats need a dot, e.g. 1.0e-5)"


def _coefficient() -> Any:
    """A required coefficient field: a finite number (its scale depends on the file's units; the
    coefficients together are checked over the operating envelope when the file is loaded,
    ``controller.model_file.ENVELOPE``)."""
    return param(expected=_NUMBER)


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

    pressure: str
    speed: str
    temperature: str
    egr: str

    def __post_init__(self) -> None:
        check(self)

    def validate(self) -> None:
        """Each unit one of those the equations know."""
        for name, allowed in _UNITS.items():
            value = getattr(self, name)
            if value not in allowed:
                raise Invalid(name, f"expected one of {', '.join(allowed)}, got {excerpt(value)}")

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

    c1: float = _coefficient()
    c2: float = _coefficient()
    c3: float = _coefficient()
    c4: float = _coefficient()
    c5: float = _coefficient()
    c6: float = _coefficient()
    c7: float = _coefficient()
    c8: float = _coefficient()
    c9: float = _coefficient()


@dataclass(frozen=True)
class CombustionCoefficients:
    """Shared CA50 coefficients of Eqs. (13)-(18), (35) (Table 5) and the polytropic exponent ``kc``."""

    c10: float = _coefficient()
    c11: float = _coefficient()
    c12: float = _coefficient()
    c13: float = _coefficient()
    c14: float = _coefficient()
    c16: float = _coefficient()
    c17: float = _coefficient()
    c18: float = _coefficient()
    kc: float = param(1.0, 1.7, lo_open=True, expected="a polytropic exponent, a number > 1 and <= 1.7")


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
