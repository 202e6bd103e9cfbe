"""The model coefficient file (schema documented in ``controller/models/paper.yaml``): read and write.

:func:`load_model` reads and checks a file (:class:`ModelFile`, loaded by :mod:`common.config`;
the rules of the numbers are on the coefficient classes of :mod:`controller.coefficients`);
:func:`format_model` / :func:`write_model` write one in the layout of ``controller/models/default.yaml``
(comment header, then ``description``, ``units``, one flow mapping per cylinder, the shared
coefficients), every coefficient with 10 significant digits in a form PyYAML reads back as a float.
Writing what was loaded loses nothing beyond those digits, and the same coefficients and header
always give the same bytes.

This module imports neither ``emulator`` nor any CAN library.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path

from common.config import Invalid, load_file
from common.text import single_line

from .coefficients import CYLINDERS, CombustionCoefficients, ControlModel, CylinderCoefficients, ModelUnits

__all__ = ["MODELS_DIR", "ModelFile", "ModelFileError", "format_model", "load_model", "write_model"]

#: Directory holding the shipped model files.
MODELS_DIR: Path = Path(__file__).resolve().parent / "models"


class ModelFileError(ValueError):
    """A model coefficient file is missing, malformed, or has an unknown/invalid key."""


_CYL_KEYS = tuple(f.name for f in fields(CylinderCoefficients))
_COMB_KEYS = tuple(f.name for f in fields(CombustionCoefficients))
_CYLINDER_KEYS = tuple(str(n) for n in CYLINDERS)


@dataclass(frozen=True)
class ModelFile:
    """A model file as written (schema in ``models/paper.yaml``; rules on the coefficient classes).

    ``cylinders`` maps the cylinder numbers 1..6 (YAML integer keys) to their coefficients.
    """

    units: ModelUnits
    cylinders: dict[str, CylinderCoefficients]
    combustion: CombustionCoefficients
    description: str = ""

    def validate(self) -> None:
        """Exactly the cylinders 1..6."""
        allowed = ", ".join(_CYLINDER_KEYS)
        for key in self.cylinders:
            if key not in _CYLINDER_KEYS:
                raise Invalid(f"cylinders.{key}", f"unknown cylinder; allowed: {allowed}")
        for key in _CYLINDER_KEYS:
            if key not in self.cylinders:
                raise Invalid(f"cylinders.{key}", f"missing (required cylinders: {allowed})")

    def model(self, source: str) -> ControlModel:
        """The :class:`ControlModel` of this file (``source``: where it came from)."""
        cylinders = tuple(self.cylinders[key] for key in _CYLINDER_KEYS)
        units, combustion = self.units, self.combustion
        return ControlModel(units, cylinders, combustion, source=source, description=self.description)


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
    model = load_file(ModelFile, path, what="model file", error=ModelFileError).model(str(path))
    _check_envelope(model, str(path))
    return model


#: The corners the coefficients are tried at before a controller starts (the paper's Table 2 widened):
#: speed rpm, intake manifold pressure bar, temperature K, EGR fraction, phi, previous SOI CAD aTDC.
ENVELOPE = {"speed_rpm": (800.0, 2000.0), "p_im_bar": (1.0, 3.2), "t_im_K": (280.0, 345.0),
            "egr": (0.0, 0.6), "phi": (0.3, 1.0), "soi_prev_cad": (-20.0, 5.0)}  # fmt: skip


def _check_envelope(model: ControlModel, source: str) -> None:
    """Every cylinder's feedforward SOI (Eq. 35) is a finite number at every corner of :data:`ENVELOPE`:
    coefficients each inside their range can still overflow together (``exp(c13 P^c14 / T)``).

    :raises ModelFileError: naming the file, the cylinder and the corner.
    """
    from .model import soi_feedforward  # controller.model imports this module

    names = tuple(ENVELOPE)
    for corner in itertools.product(*ENVELOPE.values()):
        point = dict(zip(names, corner, strict=True))
        soi_prev = point.pop("soi_prev_cad")
        for cylinder in CYLINDERS:
            try:
                soi = soi_feedforward(model, cylinder, 8.0, soi_prev, **point)
                finite = math.isfinite(soi)
            except (ArithmeticError, ValueError) as exc:  # overflow, a complex power, a domain error
                finite, soi = False, exc
            if not finite:
                where = ", ".join(f"{k} {v:g}" for k, v in point.items())
                raise ModelFileError(f"{source}: cylinder {cylinder}: the coefficients give no finite SOI "
                                     f"(Eq. 35) at {where}, previous SOI {soi_prev:g} CAD: got "
                                     f"{single_line(str(soi), 60)}")  # fmt: skip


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
