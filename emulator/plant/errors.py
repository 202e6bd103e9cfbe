"""Errors raised by the plant model."""

from __future__ import annotations


class PlantError(Exception):
    """Base class of all plant errors."""


class PlantInputError(PlantError, ValueError):
    """An input lies outside the model's envelope (the message names the input and the allowed range)."""


class PlantConfigError(PlantError, ValueError):
    """The engine configuration file is malformed (unknown or missing key, wrong type)."""


class PlantStateError(PlantError, ArithmeticError):
    """The integrated state became non-finite (a model bug, never an expected outcome)."""


def check_range(name: str, value: float, lo: float, hi: float, unit: str = "") -> float:
    """Return ``value`` as float if ``lo <= value <= hi``, else raise :class:`PlantInputError`.

    Parameters
    ----------
    name : str
        Input name used in the message, e.g. ``"speed_rpm"``.
    value : float
        The value to check.
    lo, hi : float
        Inclusive bounds.
    unit : str
        Unit appended to the range in the message.
    """
    v = float(value)
    if not (lo <= v <= hi):  # also rejects NaN
        u = f" {unit}" if unit else ""
        raise PlantInputError(f"{name}: expected {lo:g}..{hi:g}{u}, got {value!r}")
    return v
