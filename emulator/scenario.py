"""Scenario files: the one YAML format that drives every run (emulator, bench, sweeps).

```yaml
name: case1-boost-step
duration_s: 20
seed: 0                                                   # optional
noise: {ca50_ccv_std: 0.0, ca50_meas_std: 0.0}            # optional, CAD
bias: {pim_bar: 0.0, tim_K: 0.0, egr: 0.0, phi: 0.0, xr: 0.0}   # optional sensor bias
setpoints:                                                # each entry changes only the keys it names
  - {t: 0, speed_rpm: 1200, charge_temp_K: 300, boost_bar: 1.5, phi: 0.7, egr: 0.25, ca50_ref: 8}
  - {t: 10, ramp_s: 0.5, speed_rpm: 1500, phi: 0.9}      # ramp_s 0 or absent = step
  - {t: 15, ramp_s: {phi: 0.5}, phi: 0.7, egr: 0.5}      # per key: phi ramps, egr steps
faults: []                                                # optional, see emulator.faults
```

Every error is a :class:`ScenarioError` whose text names the file, the key and what is allowed;
it is raised before any bus is opened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from common.yamlfile import read_yaml
from dbc import Codec

from .faults import Fault, FaultError, parse_fault

#: Setpoint keys, their allowed range and unit. The envelope is the paper's Table 2 widened a little
#: (the plant's own limits are wider still; see emulator/plant/README.md).
SETPOINT_KEYS: dict[str, tuple[float, float, str]] = {
    "speed_rpm": (800.0, 2000.0, "rpm"),
    "charge_temp_K": (280.0, 345.0, "K"),
    "boost_bar": (1.0, 3.2, "bar absolute"),
    "phi": (0.3, 1.0, ""),
    "egr": (0.0, 0.6, "fraction"),
    "ca50_ref": (-5.0, 25.0, "CAD aTDC"),
}
NOISE_KEYS: dict[str, tuple[float, float, str]] = {
    "ca50_ccv_std": (0.0, 5.0, "CAD"),
    "ca50_meas_std": (0.0, 5.0, "CAD"),
}
BIAS_KEYS: dict[str, tuple[float, float, str]] = {
    "pim_bar": (-0.5, 0.5, "bar"),
    "tim_K": (-20.0, 20.0, "K"),
    "egr": (-0.2, 0.2, "fraction"),
    "phi": (-0.2, 0.2, ""),
    "xr": (-0.05, 0.05, "fraction"),
}
TOP_KEYS = {"name", "duration_s", "seed", "noise", "bias", "setpoints", "faults", "description"}


class ScenarioError(ValueError):
    """A scenario file is malformed or leaves the envelope; the text is one line for the user."""


@dataclass(frozen=True)
class Setpoint:
    """One entry of ``setpoints``: at ``t_s`` each named key moves to its value over its ramp time
    (``ramp_s`` per key in seconds; 0 = step)."""

    t_s: float
    ramp_s: dict[str, float]
    values: dict[str, float]


@dataclass(frozen=True)
class Scenario:
    name: str
    duration_s: float
    setpoints: tuple[Setpoint, ...]
    seed: int | None = None
    noise: dict[str, float] = field(default_factory=dict)
    bias: dict[str, float] = field(default_factory=dict)
    faults: tuple[Fault, ...] = ()
    source: str = "<scenario>"

    def targets_at(self, t_s: float) -> dict[str, float]:
        """All setpoint keys in force at simulated time ``t_s`` (ramps interpolated linearly)."""
        current = dict(self.setpoints[0].values)
        for entry in self.setpoints[1:]:
            if t_s < entry.t_s:
                break
            for key, target in entry.values.items():
                start = current[key]
                ramp = entry.ramp_s.get(key, 0.0)
                if ramp > 0 and t_s < entry.t_s + ramp:
                    current[key] = start + (target - start) * (t_s - entry.t_s) / ramp
                else:
                    current[key] = target
        return current

    def phase_at(self, t_s: float) -> int:
        """Index of the latest setpoint entry whose time has come (the operating phase)."""
        phase = 0
        for index, entry in enumerate(self.setpoints):
            if entry.t_s <= t_s:
                phase = index
        return phase

    def change_times(self) -> list[float]:
        return [entry.t_s for entry in self.setpoints[1:]]


def _number(source: str, where: str, value: object, lo: float, hi: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise ScenarioError(
            f"{source}: {where}: expected a number in {lo:g}..{hi:g} {unit}, but got {value!r}"
        )
    if not lo <= float(value) <= hi:
        raise ScenarioError(f"{source}: {where}: expected {lo:g}..{hi:g} {unit}, but got {value}".rstrip())
    return float(value)


def _section(
    source: str, raw: object, name: str, keys: dict[str, tuple[float, float, str]]
) -> dict[str, float]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: {name}: expected a mapping of {sorted(keys)}, but got {raw!r}")
    out = {}
    for key, value in raw.items():
        if key not in keys:
            raise ScenarioError(f"{source}: {name}.{key}: unknown key; allowed: {', '.join(sorted(keys))}")
        out[key] = _number(source, f"{name}.{key}", value, *keys[key])
    return out


def _ramps(source: str, where: str, raw: object, values: dict[str, float]) -> dict[str, float]:
    """``ramp_s``: one number for every key of the entry, or a mapping key -> seconds (others step)."""
    if isinstance(raw, dict):
        out = {}
        for key, seconds in raw.items():
            if key not in values:
                raise ScenarioError(
                    f"{source}: {where}.ramp_s.{key}: expected a key this entry sets ({', '.join(values)})"
                )
            out[key] = _number(source, f"{where}.ramp_s.{key}", seconds, 0.0, 600.0, "s")
        return out
    seconds = _number(source, f"{where}.ramp_s", raw, 0.0, 600.0, "s")
    return {key: seconds for key in values} if seconds > 0 else {}


def parse_scenario(data: object, source: str = "<scenario>") -> Scenario:
    """Validate a scenario mapping (as loaded from YAML).

    :raises ScenarioError: naming ``source``, the key and the allowed range.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a YAML mapping with keys {sorted(TOP_KEYS)}")
    for key in data:
        if key not in TOP_KEYS:
            raise ScenarioError(f"{source}: {key}: unknown key; allowed: {', '.join(sorted(TOP_KEYS))}")
    for key in ("name", "duration_s", "setpoints"):
        if key not in data:
            raise ScenarioError(f"{source}: {key}: missing (required keys: name, duration_s, setpoints)")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError(f"{source}: name: expected a non-empty string, but got {name!r}")
    duration = _number(source, "duration_s", data["duration_s"], 0.1, 36000.0, "s")
    seed = data.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f"{source}: seed: expected a non-negative integer, but got {seed!r}")
    raw_points = data["setpoints"]
    if not isinstance(raw_points, list) or not raw_points:
        raise ScenarioError(f"{source}: setpoints: expected a non-empty list of mappings")
    points: list[Setpoint] = []
    last_t = -1.0
    for index, raw in enumerate(raw_points):
        where = f"setpoints[{index}]"
        if not isinstance(raw, dict):
            raise ScenarioError(f"{source}: {where}: expected a mapping, but got {raw!r}")
        allowed = set(SETPOINT_KEYS) | {"t", "ramp_s"}
        for key in raw:
            if key not in allowed:
                raise ScenarioError(
                    f"{source}: {where}.{key}: unknown key; allowed: {', '.join(sorted(allowed))}"
                )
        if "t" not in raw:
            raise ScenarioError(f"{source}: {where}.t: missing (seconds from the start)")
        t_s = _number(source, f"{where}.t", raw["t"], 0.0, duration, "s")
        if index == 0 and t_s != 0.0:
            raise ScenarioError(f"{source}: {where}.t: expected 0 for the first setpoint, but got {raw['t']}")
        if t_s <= last_t:
            raise ScenarioError(
                f"{source}: {where}.t: expected a time after {last_t:g} s, but got {raw['t']}"
            )
        last_t = t_s
        raw_ramp = raw.get("ramp_s", 0.0)
        values = {
            k: _number(source, f"{where}.{k}", v, *SETPOINT_KEYS[k])
            for k, v in raw.items()
            if k in SETPOINT_KEYS
        }
        if index == 0:
            missing = [k for k in SETPOINT_KEYS if k not in values]
            if missing:
                raise ScenarioError(
                    f"{source}: {where}: missing {', '.join(missing)} (the first setpoint names every key)"
                )
            if raw_ramp:
                raise ScenarioError(
                    f"{source}: {where}.ramp_s: expected 0 for the first setpoint, but got {raw_ramp!r}"
                )
        elif not values:
            raise ScenarioError(f"{source}: {where}: names no setpoint key ({', '.join(SETPOINT_KEYS)})")
        points.append(Setpoint(t_s, _ramps(source, where, raw_ramp, values), values))
    raw_faults = data.get("faults") or []
    if not isinstance(raw_faults, list):
        raise ScenarioError(f"{source}: faults: expected a list, but got {raw_faults!r}")
    try:
        faults = [parse_fault(raw, f"faults[{i}]", Codec.default()) for i, raw in enumerate(raw_faults)]
    except FaultError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    scenario = Scenario(
        name=name,
        duration_s=duration,
        setpoints=tuple(points),
        seed=seed,
        noise=_section(source, data.get("noise"), "noise", NOISE_KEYS),
        bias=_section(source, data.get("bias"), "bias", BIAS_KEYS),
        faults=tuple(faults),
        source=source,
    )
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    :raises ScenarioError: missing file, bad YAML, unknown keys, missing keys, out-of-envelope values.
    """
    return parse_scenario(read_yaml(path, "scenario file", ScenarioError), str(path))
