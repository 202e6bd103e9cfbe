"""The model coefficient file (schema documented in ``controller/models/paper.yaml``): read and write.

:func:`load_model` reads and checks a file; :func:`format_model` / :func:`write_model` write one in
the layout of ``controller/models/default.yaml`` (comment header, then ``description``, ``units``,
one flow mapping per cylinder, the shared coefficients), every coefficient with 10 significant
digits in a form PyYAML reads back as a float. Writing what was loaded loses nothing beyond those
digits, and the same coefficients and header always give the same bytes.

This module imports neither ``emulator`` nor any CAN library.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import astuple, fields
from pathlib import Path
from typing import Any

from common.yamlfile import read_yaml

from .coefficients import CYLINDERS, CombustionCoefficients, ControlModel, CylinderCoefficients, ModelUnits

__all__ = ["MODELS_DIR", "ModelFileError", "format_model", "load_model", "write_model"]

#: Directory holding the shipped model files.
MODELS_DIR: Path = Path(__file__).resolve().parent / "models"


class ModelFileError(ValueError):
    """A model coefficient file is missing, malformed, or has an unknown/invalid key."""


_TOP_KEYS = ("units", "cylinders", "combustion", "description")
_UNIT_KEYS = tuple(f.name for f in fields(ModelUnits))
_CYL_KEYS = tuple(f.name for f in fields(CylinderCoefficients))
_COMB_KEYS = tuple(f.name for f in fields(CombustionCoefficients))


def _err(path: Path | str, key: str, msg: str) -> ModelFileError:
    return ModelFileError(f"{path}: {key}: {msg}")


def _check_keys(path: Path | str, where: str, data: Any, allowed: tuple[str, ...], required: bool) -> None:
    if not isinstance(data, Mapping):
        raise _err(path, where, f"Expected a mapping, but got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            prefix = f"{where}." if where else ""
            raise _err(path, f"{prefix}{key}", f"Unknown key; expected one of {list(allowed)}")
    if required:
        for key in allowed:
            if key not in data:
                prefix = f"{where}." if where else ""
                raise _err(path, f"{prefix}{key}", "Missing key")


def _number(path: Path | str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        hint = " (YAML 1.1 floats need a dot, e.g. 1.0e-5)" if isinstance(value, str) else ""
        raise _err(path, key, f"Expected a number, but got {value!r}{hint}")
    x = float(value)
    if not math.isfinite(x):
        raise _err(path, key, f"Expected a finite number, but got {value!r}")
    return x


def _parse_model(path: Path | str, data: Any) -> ControlModel:
    _check_keys(path, "", data, _TOP_KEYS, required=False)
    for key in ("units", "cylinders", "combustion"):
        if key not in data:
            raise _err(path, key, "Missing key")
    units_raw = data["units"]
    _check_keys(path, "units", units_raw, _UNIT_KEYS, required=True)
    try:
        units = ModelUnits(**{k: str(units_raw[k]) for k in _UNIT_KEYS})
    except ValueError as exc:
        raise _err(path, "units", str(exc)) from exc

    cyl_raw = data["cylinders"]
    if not isinstance(cyl_raw, Mapping):
        raise _err(path, "cylinders", f"Expected a mapping 1..6, but got {type(cyl_raw).__name__}")
    for key in cyl_raw:
        if isinstance(key, bool) or key not in CYLINDERS:
            raise _err(path, f"cylinders.{key}", "Unknown cylinder; expected integer keys 1..6")
    cylinders = []
    for n in CYLINDERS:
        if n not in cyl_raw:
            raise _err(path, f"cylinders.{n}", "Missing cylinder")
        where = f"cylinders.{n}"
        _check_keys(path, where, cyl_raw[n], _CYL_KEYS, required=True)
        cylinders.append(
            CylinderCoefficients(**{k: _number(path, f"{where}.{k}", cyl_raw[n][k]) for k in _CYL_KEYS})
        )

    comb_raw = data["combustion"]
    _check_keys(path, "combustion", comb_raw, _COMB_KEYS, required=True)
    combustion = CombustionCoefficients(
        **{k: _number(path, f"combustion.{k}", comb_raw[k]) for k in _COMB_KEYS}
    )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _err(path, "description", f"Expected a string, but got {description!r}")
    return ControlModel(
        units=units,
        cylinders=tuple(cylinders),
        combustion=combustion,
        source=str(path),
        description=description,
    )


def load_model(path: str | Path | None = None) -> ControlModel:
    """Load model coefficients from a YAML file (schema documented in ``models/paper.yaml``).

    Parameters
    ----------
    path : str or Path, optional
        Model file. ``None`` loads ``controller/models/default.yaml`` if it exists (written by the
        calibration step), else ``controller/models/paper.yaml`` (the paper's Tables 3-5).

    Returns
    -------
    ControlModel

    Raises
    ------
    ModelFileError
        File missing or not YAML, unknown keys, missing cylinders/keys, non-numeric or non-finite
        coefficients, unsupported units. The message names the file and the key.
    """
    if path is None:
        default = MODELS_DIR / "default.yaml"
        path = default if default.exists() else MODELS_DIR / "paper.yaml"
    path = Path(path)
    return _parse_model(path, read_yaml(path, "model file", ModelFileError))


def _num(x: float) -> str:
    """YAML 1.1 float that PyYAML reads back as a float (mantissa with a dot, signed exponent)."""
    return format(float(x), ".9e")


def format_model(model: ControlModel, header: Sequence[str] = ()) -> str:
    """The text of a model file holding ``model`` (read back by :func:`load_model`).

    Parameters
    ----------
    model : ControlModel
        Units, coefficients and description to write (``model.source`` is not written).
    header : sequence of str
        Comment lines written first, each prefixed with ``"# "`` (no newlines inside a line).

    Returns
    -------
    str
        YAML text ending with a newline; coefficients as ``%.9e`` (10 significant digits).

    Raises
    ------
    ValueError
        A header line contains a newline, or a coefficient is not finite.
    """
    for h in header:
        if "\n" in h or "\r" in h:
            raise ValueError(f"header: expected single lines, but got {h!r}")
    for value in (*(v for c in model.cylinders for v in astuple(c)), *astuple(model.combustion)):
        if not math.isfinite(value):
            raise ValueError(f"coefficients: expected finite numbers, but got {value!r}")
    u = model.units
    lines = [f"# {h}".rstrip() for h in header]
    lines += [
        f"description: {json.dumps(model.description)}",
        "units:",
        f"  pressure: {u.pressure}",
        f"  speed: {u.speed}",
        f"  temperature: {u.temperature}",
        f"  egr: {u.egr}",
        "cylinders:",
    ]
    for n, coeffs in zip(CYLINDERS, model.cylinders, strict=True):
        inner = ", ".join(f"{k}: {_num(getattr(coeffs, k))}" for k in _CYL_KEYS)
        lines.append(f"  {n}: {{{inner}}}")
    lines.append("combustion:")
    lines += [f"  {k}: {_num(getattr(model.combustion, k))}" for k in _COMB_KEYS]
    return "\n".join(lines) + "\n"


def write_model(path: str | Path, model: ControlModel, header: Sequence[str] = ()) -> Path:
    """Write ``model`` to ``path`` as :func:`format_model` (parent directories created).

    Returns
    -------
    Path
        The written file.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(format_model(model, header), encoding="utf-8")
    return out
