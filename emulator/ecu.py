"""The engine ECU's injection-command rules: safe window, rate limit, timeout, base map, lockstep wait.

Read from the optional ``ecu:`` section of the engine configuration file; every key has a
documented default (see :class:`EcuConfig`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any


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
    """

    controller_address: int = 0x27
    soi_window_cad: tuple[float, float] = (-20.0, 5.0)
    soi_rate_cad_per_cycle: float = 5.0
    cmd_timeout_cycles: int = 3
    latch_advance_cad: float = 25.0
    command_horizon_cycles: int = 2
    lockstep_wait_s: float = 1.0
    base_soi_cad: float | tuple[tuple[float, ...], ...] = -6.0
    base_map_speed_rpm: tuple[float, ...] = ()
    base_map_boost_bar: tuple[float, ...] = ()
    soi_override_cad: float | None = None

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


def _real(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _axis(values: Any) -> bool:
    return (
        isinstance(values, list)
        and len(values) >= 1
        and all(_real(v) for v in values)
        and all(a < b for a, b in zip(values, values[1:], strict=False))
    )


def parse_ecu_config(raw: Any, source: str = "<engine>") -> EcuConfig:
    """Validate an ``ecu:`` mapping.

    :raises EcuConfigError: unknown key, wrong type, or a value outside its range.
    """
    if raw is None:
        return EcuConfig()
    if not isinstance(raw, dict):
        raise EcuConfigError(f"{source}: ecu: expected a mapping, but got {raw!r}")
    known = {f.name for f in fields(EcuConfig)}
    for key in raw:
        if key not in known:
            raise EcuConfigError(f"{source}: ecu.{key}: unknown key; allowed: {', '.join(sorted(known))}")

    def num(key: str, lo: float, hi: float) -> float | None:
        if key not in raw:
            return None
        value = raw[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise EcuConfigError(
                f"{source}: ecu.{key}: expected a number in {lo:g}..{hi:g}, but got {value!r}"
            )
        if not lo <= value <= hi:
            raise EcuConfigError(f"{source}: ecu.{key}: expected {lo:g}..{hi:g}, but got {value}")
        return float(value)

    out: dict[str, Any] = {}
    address = num("controller_address", 0, 253)
    if address is not None:
        out["controller_address"] = int(address)
    if "soi_window_cad" in raw:
        window = raw["soi_window_cad"]
        if (
            not isinstance(window, list | tuple)
            or len(window) != 2
            or not all(_real(v) and -30 <= v <= 10.9 for v in window)
            or window[0] >= window[1]
        ):
            raise EcuConfigError(
                f"{source}: ecu.soi_window_cad: expected [min, max] with -30 <= min < max <= 10.9 CAD, "
                f"but got {window!r}"
            )
        out["soi_window_cad"] = (float(window[0]), float(window[1]))
    for key, lo, hi in (
        ("soi_override_cad", -30.0, 10.9),
        ("soi_rate_cad_per_cycle", 0.01, 40.0),
        ("latch_advance_cad", 1.0, 100.0),
        ("lockstep_wait_s", 0.001, 60.0),
    ):
        value = num(key, lo, hi)
        if value is not None:
            out[key] = value
    for key, lo, hi in (("cmd_timeout_cycles", 1, 1000), ("command_horizon_cycles", 1, 100)):
        value = num(key, lo, hi)
        if value is not None:
            out[key] = int(value)
    if "base_soi_cad" in raw:
        base = raw["base_soi_cad"]
        if _real(base):
            out["base_soi_cad"] = float(base)
        else:
            speeds = raw.get("base_map_speed_rpm")
            boosts = raw.get("base_map_boost_bar")
            ok = (
                isinstance(base, list)
                and _axis(speeds)
                and _axis(boosts)
                and len(base) == len(speeds) >= 1  # type: ignore[arg-type]
                and all(
                    isinstance(row, list) and len(row) == len(boosts) and all(_real(v) for v in row)  # type: ignore[arg-type]
                    for row in base
                )
            )
            if not ok:
                raise EcuConfigError(
                    f"{source}: ecu.base_soi_cad: expected a number, or a table of numbers with one row per "
                    "base_map_speed_rpm entry and one column per base_map_boost_bar entry (axes of numbers, "
                    "strictly ascending)"
                )
            out["base_soi_cad"] = tuple(tuple(float(v) for v in row) for row in base)
            out["base_map_speed_rpm"] = tuple(float(v) for v in speeds)
            out["base_map_boost_bar"] = tuple(float(v) for v in boosts)
    config = EcuConfig(**out)
    lo, hi = config.soi_window_cad
    bases = (
        [config.base_soi_cad]
        if isinstance(config.base_soi_cad, float)
        else [v for r in config.base_soi_cad for v in r]
    )
    if not all(lo <= v <= hi for v in bases):
        raise EcuConfigError(
            f"{source}: ecu.base_soi_cad: expected values inside soi_window_cad {lo:g}..{hi:g} CAD, "
            f"but got {raw['base_soi_cad']!r}"
        )
    if config.latch_advance_cad < -config.soi_window_cad[0]:
        raise EcuConfigError(
            f"{source}: ecu.latch_advance_cad: expected >= {-config.soi_window_cad[0]:g} CAD (the earliest "
            f"SOI of the safe window), but got {config.latch_advance_cad:g}"
        )
    return config
