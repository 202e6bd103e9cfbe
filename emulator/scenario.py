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
engine: worn-injectors                                    # optional: a shipped engine or a file
drive_cycle: cycles/transient.csv                         # optional: setpoints from a time series
```

``drive_cycle`` (relative to the scenario file) replaces the keys it has columns for at every time,
interpolated linearly (:mod:`emulator.drive_cycle`).

Every error is a :class:`ScenarioError` whose text names the file, the key and what is allowed;
it is raised before any bus is opened.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import engines
from common.config import Bounds, Invalid, check_text, load, param
from common.text import excerpt
from common.yamlfile import read_yaml
from dbc import Codec

from .drive_cycle import DriveCycle, DriveCycleError, load_drive_cycle
from .faults import Fault, FaultError, parse_fault


class ScenarioError(ValueError):
    """A scenario file is malformed or leaves the envelope; the text is one line for the user."""


#: The operating envelope of a setpoint is the paper's Table 2 widened a little (the plant's own limits
#: are wider still; see emulator/plant/README.md).
@dataclass(frozen=True)
class SetpointEntry:
    """One ``setpoints`` entry as written: its time, its ramp(s), and the keys it changes."""

    t: float = param(0.0, 36000.0, "s")
    ramp_s: float | dict[str, float] = param(0.0, 600.0, "s", default=0.0)
    speed_rpm: float | None = param(800.0, 2100.0, "rpm", default=None)  # to the rated speed
    charge_temp_K: float | None = param(280.0, 345.0, "K", default=None)
    boost_bar: float | None = param(1.0, 3.2, "bar absolute", default=None)
    phi: float | None = param(0.3, 1.0, default=None)
    egr: float | None = param(0.0, 0.6, "fraction", default=None)
    ca50_ref: float | None = param(-5.0, 25.0, "CAD aTDC", default=None)

    def values(self) -> dict[str, float]:
        """The setpoint keys this entry names."""
        return {k: getattr(self, k) for k in SETPOINT_KEYS if getattr(self, k) is not None}

    def validate(self) -> None:
        """A ramp per key may only name keys the entry sets."""
        if isinstance(self.ramp_s, dict):
            values = self.values()
            for key in self.ramp_s:
                if key not in values:
                    raise Invalid(f"ramp_s.{key}", f"expected a key this entry sets ({', '.join(values)})")


SETPOINT_KEYS = tuple(f.name for f in fields(SetpointEntry) if f.name not in ("t", "ramp_s"))
#: The envelope of each setpoint key (a drive cycle's columns are checked against it).
SETPOINT_LIMITS = {
    f.name: f.metadata["common.config"].bounds for f in fields(SetpointEntry) if f.name in SETPOINT_KEYS
}


@dataclass(frozen=True)
class Noise:
    """Combustion noise, standard deviations in CAD."""

    ca50_ccv_std: float = param(0.0, 5.0, "CAD", default=0.0)
    ca50_meas_std: float = param(0.0, 5.0, "CAD", default=0.0)


@dataclass(frozen=True)
class Bias:
    """Constant sensor bias (the paper's Table 11 studies)."""

    pim_bar: float = param(-0.5, 0.5, "bar", default=0.0)
    tim_K: float = param(-20.0, 20.0, "K", default=0.0)
    egr: float = param(-0.2, 0.2, "fraction", default=0.0)
    phi: float = param(-0.2, 0.2, default=0.0)
    xr: float = param(-0.05, 0.05, "fraction", default=0.0)


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file as written (see the module docstring); ``faults`` are checked by
    :func:`emulator.faults.parse_fault` against the DBC."""

    name: str
    duration_s: float = param(0.1, 36000.0, "s")
    setpoints: tuple[SetpointEntry, ...] = param()
    seed: int | None = param(0, 2**32 - 1, default=None)
    noise: Noise | None = None
    bias: Bias | None = None
    faults: tuple[Any, ...] | None = None
    engine: str | None = None
    description: Any = None
    drive_cycle: str | None = None

    def validate(self) -> None:
        """A printable name and engine; setpoint order and coverage: the first at t = 0 names every key
        with no ramp; the others follow in time up to ``duration_s`` and name at least one key."""
        check_text("name", self.name, "a scenario name")
        if self.engine is not None:
            check_text("engine", self.engine, "a shipped engine's name or a file path", max_chars=1024)
        if not self.setpoints:
            raise Invalid("setpoints", "expected a non-empty list of mappings")
        last_t = -1.0
        for index, entry in enumerate(self.setpoints):
            where = f"setpoints[{index}]"
            Bounds(0.0, self.duration_s, "s").check(f"{where}.t", entry.t)
            if index == 0 and entry.t != 0.0:
                raise Invalid(f"{where}.t", f"expected 0 for the first setpoint, got {excerpt(entry.t)}")
            if entry.t <= last_t:
                raise Invalid(f"{where}.t", f"expected a time after {last_t:g} s, got {excerpt(entry.t)}")
            last_t = entry.t
            values = entry.values()
            if index == 0:
                missing = [k for k in SETPOINT_KEYS if k not in values]
                if missing:
                    raise Invalid(where, f"missing {', '.join(missing)} (the first setpoint names every key)")
                if entry.ramp_s:
                    problem = f"expected 0 for the first setpoint, got {excerpt(entry.ramp_s)}"
                    raise Invalid(f"{where}.ramp_s", problem)
            elif not values:
                raise Invalid(where, f"names no setpoint key ({', '.join(SETPOINT_KEYS)})")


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
    #: the engine the scenario runs on (a shipped engine's name or a path relative to the scenario
    #: file), ``None``: the default; ``--engine`` overrides it
    engine: str | None = None
    #: setpoints from a time series (``drive_cycle:``); its columns replace those keys at every time
    drive_cycle: DriveCycle | None = None

    def engine_file(self) -> str | None:
        """The scenario's engine as ``--engine`` takes it (relative paths resolved against the file)."""
        if self.engine is None:
            return None
        return str(engines.resolve(self.engine, relative_to=Path(self.source).parent))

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
        if self.drive_cycle is not None:
            current.update(self.drive_cycle.at(t_s))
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


def _setpoint(entry: SetpointEntry) -> Setpoint:
    """``ramp_s``: one number for every key of the entry, or a mapping key -> seconds (others step)."""
    values = entry.values()
    if isinstance(entry.ramp_s, dict):
        ramps = dict(entry.ramp_s)
    else:
        ramps = {key: entry.ramp_s for key in values} if entry.ramp_s > 0 else {}
    return Setpoint(entry.t, ramps, values)


def parse_scenario(data: object, source: str = "<scenario>") -> Scenario:
    """Validate a scenario mapping (as loaded from YAML).

    :raises ScenarioError: naming ``source``, the key and the allowed range.
    """
    raw = load(ScenarioFile, data, source=source, error=ScenarioError)
    if raw.engine is not None:
        try:
            engines.resolve(raw.engine, relative_to=Path(source).parent)
        except engines.EngineFileError as exc:
            raise ScenarioError(f"{source}: engine: {exc}") from None
    try:
        codec = Codec.default()
        faults = [parse_fault(f, f"faults[{i}]", codec, source) for i, f in enumerate(raw.faults or ())]
    except FaultError as exc:
        raise ScenarioError(str(exc)) from None
    cycle = None
    if raw.drive_cycle is not None:
        try:
            cycle = load_drive_cycle(Path(source).parent / raw.drive_cycle, SETPOINT_LIMITS)
        except DriveCycleError as exc:
            raise ScenarioError(f"{source}: drive_cycle: {exc}") from None
    return Scenario(
        name=raw.name,
        duration_s=raw.duration_s,
        setpoints=tuple(_setpoint(entry) for entry in raw.setpoints),
        seed=raw.seed,
        noise=asdict(raw.noise or Noise()),
        bias=asdict(raw.bias or Bias()),
        faults=tuple(faults),
        source=source,
        engine=raw.engine,
        drive_cycle=cycle,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    :raises ScenarioError: missing file, bad YAML, unknown keys, missing keys, out-of-envelope values.
    """
    return parse_scenario(read_yaml(path, "scenario file", ScenarioError), str(path))
