"""The operating envelope of an engine's plant model (``envelope:`` in the engine file).

Every operating-point target a scenario sets and every commanded SOI is checked against it before the
plant runs (:meth:`emulator.plant.Engine.set_targets`, :meth:`~emulator.plant.Engine.combust`): the
ranges the model's parameters were sized for, an engine fact like the others. The bounds on each pair
are the file format's (what any engine file may say); the engine file says what this engine holds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from common.config import Invalid, param, unit_of


@dataclass(frozen=True)
class Envelope:
    """[lo, hi] of each operating-point input.

    speed_rpm: engine speed, rpm (up to the rated speed); charge_temp_K: intake manifold temperature, K;
    boost_bar: absolute intake manifold pressure, bar; phi: equivalence ratio, -; egr: EGR mass
    fraction, -; soi_cad: start of injection, CAD aTDC.
    """

    speed_rpm: tuple[float, float] = param(100.0, 5000.0, "rpm")
    charge_temp_K: tuple[float, float] = param(200.0, 500.0, "K")
    boost_bar: tuple[float, float] = param(0.5, 6.0, "bar")
    phi: tuple[float, float] = param(0.0, 1.5, "-")
    egr: tuple[float, float] = param(0.0, 0.9, "-")
    soi_cad: tuple[float, float] = param(-60.0, 30.0, "CAD aTDC")

    def validate(self) -> None:
        for name, (lo, hi) in self.ranges().items():
            if not lo < hi:
                raise Invalid(name, f"expected [lo, hi] with lo < hi, got [{lo:g}, {hi:g}]")

    def ranges(self) -> dict[str, tuple[float, float]]:
        """Input name -> (lo, hi)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def range_of(self, name: str) -> tuple[float, float, str]:
        """(lo, hi, unit) of input ``name``, for :func:`emulator.plant.errors.check_range`."""
        lo, hi = getattr(self, name)
        return lo, hi, unit_of(Envelope, name)
