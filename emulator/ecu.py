"""The engine ECU's injection-command rules: safe window, rate limit, timeout, base map, lockstep wait.

Read from the optional ``ecu:`` section of the engine configuration file; every key has a
documented default and its allowed range next to it (see :class:`EcuConfig`, :mod:`common.config`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from common.config import Invalid, load, param
from common.text import excerpt
from j1939.config import EngineJ1939

SOI_LIMITS_CAD = (-30.0, 10.9)  #: the widest SOI the emulated injector accepts, CAD aTDC
_WINDOW = "[min, max] with -30 <= min < max <= 10.9 CAD"
_AXIS = "a list of numbers, strictly ascending (an axis of the base_soi_cad table)"
_SPEED_AXIS = "a list of numbers, strictly ascending (an axis of the base_soi_cad table, 0..5000 rpm)"
_BOOST_AXIS = "a list of numbers, strictly ascending (an axis of the base_soi_cad table, 0..10 bar)"
_TABLE = (
    "a number, or a table of numbers with one row per base_map_speed_rpm entry and one column per "
    "base_map_boost_bar entry (axes of numbers, strictly ascending)"
)


class EcuConfigError(ValueError):
    """A bad ``ecu:`` setting; the text names the key and what is allowed."""


@dataclass(frozen=True)
class EcuConfig:
    """Injection-command intake settings of the emulated ECU.

    Attributes
    ----------
    controller_address : J1939 source address SOI_CMD frames must come from (default 0x27).
    soi_window_cad : safe SOI window (min, max) in CAD aTDC every command is clamped to (-20, 5).
    soi_rate_cad_per_cycle : largest SOI change per engine cycle of one cylinder (5 CAD).
    cmd_timeout_cycles : cycles without a valid command after which a cylinder runs the base map (3).
    latch_advance_cad : the ECU latches a cylinder's SOI this many CAD before its TDC; a command must
        arrive before then (25 CAD; must be >= -soi_window_cad[0]).
    command_horizon_cycles : a command may be at most this many cycles ahead of the cylinder's next
        injection (2).
    lockstep_wait_s : in lockstep, the longest wall-clock wait for a cylinder's command (1.0 s).
    base_soi_cad : the base SOI map: one value, or a table over speed and boost (see base_soi_at).
    base_map_speed_rpm / base_map_boost_bar : the table's axes when ``base_soi_cad`` is a table.
    soi_override_cad : calibration-tool override: from cycle 2 on every cylinder injects at this SOI
        and SOI commands are ignored (not waited for in lockstep); ``None`` (default) = off.
    j1939 : the engine's J1939 NAME, address and identification (:class:`j1939.config.J1939Config`;
        defaults: function 0 = engine, address 0x00, follows the claim of NAME function 130).
    """

    controller_address: int = param(0, 253, default=0x27)
    soi_window_cad: tuple[float, float] = param(
        *SOI_LIMITS_CAD, "CAD", default=(-20.0, 5.0), expected=_WINDOW
    )
    soi_rate_cad_per_cycle: float = param(0.01, 40.0, "CAD", default=5.0)
    cmd_timeout_cycles: int = param(1, 1000, default=3)
    latch_advance_cad: float = param(1.0, 100.0, "CAD", default=25.0)
    command_horizon_cycles: int = param(1, 100, default=2)
    lockstep_wait_s: float = param(0.001, 60.0, "s", default=1.0)
    base_soi_cad: float | tuple[tuple[float, ...], ...] = param(default=-6.0, expected=_TABLE)
    base_map_speed_rpm: tuple[float, ...] = param(0.0, 5000.0, "rpm", default=(), expected=_SPEED_AXIS)
    base_map_boost_bar: tuple[float, ...] = param(0.0, 10.0, "bar", default=(), expected=_BOOST_AXIS)
    soi_override_cad: float | None = param(*SOI_LIMITS_CAD, "CAD", default=None)
    j1939: EngineJ1939 = field(default_factory=EngineJ1939)

    def validate(self) -> None:
        """Cross-field rules: window order, table shape and axes, base map inside the window, latch."""
        lo, hi = self.soi_window_cad
        if not lo < hi:
            raise Invalid("soi_window_cad", f"expected {_WINDOW}, got {excerpt(list(self.soi_window_cad))}")
        if isinstance(self.base_soi_cad, tuple):
            for name in ("base_map_speed_rpm", "base_map_boost_bar"):
                axis = getattr(self, name)
                if not all(a < b for a, b in zip(axis, axis[1:], strict=False)):
                    raise Invalid(name, f"expected {_AXIS}, got {excerpt(list(axis))}")
            rows, cols = len(self.base_map_speed_rpm), len(self.base_map_boost_bar)
            if not rows or not cols or len(self.base_soi_cad) != rows or any(
                len(row) != cols for row in self.base_soi_cad
            ):
                raise Invalid("base_soi_cad", f"expected {_TABLE}, got {len(self.base_soi_cad)} rows "
                                              f"for {rows} speeds x {cols} boosts")  # fmt: skip
            bases = [v for row in self.base_soi_cad for v in row]
        else:
            bases = [self.base_soi_cad]
        if not all(lo <= v <= hi for v in bases):
            raise Invalid(
                "base_soi_cad",
                f"expected values inside soi_window_cad {lo:g}..{hi:g} CAD, got {excerpt(self.base_soi_cad)}",
            )
        if self.latch_advance_cad < -lo:
            raise Invalid(
                "latch_advance_cad",
                f"expected >= {-lo:g} CAD (the earliest SOI of the safe window), "
                f"got {self.latch_advance_cad:g}",
            )

    def clamp(self, soi_cad: float) -> float:
        lo, hi = self.soi_window_cad
        return min(max(soi_cad, lo), hi)

    def base_soi_at(self, speed_rpm: float, boost_bar: float) -> float:
        """Base SOI map (CAD aTDC), bilinear in speed and boost, clamped at the table's edges."""
        if isinstance(self.base_soi_cad, int | float):
            return float(self.base_soi_cad)
        table = self.base_soi_cad
        i, fi = _locate(self.base_map_speed_rpm, speed_rpm)
        j, fj = _locate(self.base_map_boost_bar, boost_bar)
        i1 = min(i + 1, len(self.base_map_speed_rpm) - 1)
        j1 = min(j + 1, len(self.base_map_boost_bar) - 1)
        low = table[i][j] * (1 - fj) + table[i][j1] * fj
        high = table[i1][j] * (1 - fj) + table[i1][j1] * fj
        return self.clamp(low * (1 - fi) + high * fi)


def _locate(axis: tuple[float, ...], x: float) -> tuple[int, float]:
    if x <= axis[0]:
        return 0, 0.0
    for k in range(len(axis) - 1):
        if x <= axis[k + 1]:
            return k, (x - axis[k]) / (axis[k + 1] - axis[k])
    return len(axis) - 1, 0.0


def parse_ecu_config(raw: Any, source: str = "<engine>") -> EcuConfig:
    """Validate an ``ecu:`` mapping (``None``: the defaults).

    :raises EcuConfigError: ``"<source>: ecu.<key>: ..."`` for an unknown key, a wrong type, or a value
        outside its range.
    """
    if raw is None:
        return EcuConfig()
    return load(EcuConfig, raw, source=source, error=EcuConfigError, where="ecu")
