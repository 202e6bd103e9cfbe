"""Campaign files: which runs a campaign is made of (a matrix, seeded random draws, or both).

```yaml
name: robustness                # names the campaign in its report
duration_s: 20                  # optional: every run's simulated time (default: each scenario's)
model: my-model.yaml            # optional: the controller model file (default: the controller's)
matrix:                         # every combination of the lists (a cartesian product)
  scenarios: [../scenarios/case1.yaml, ../scenarios/case2.yaml]   # relative to this file
  laws: [adaptive, pid]         # the controller's law names, or [all]
  engines: [maxxforce13, large-spread]   # optional: shipped engines or files (default: each scenario's)
  seeds: [0, 1]                 # optional (default [0]): the plant's random seed of the run
  bias: {pim_bar: [0.0, 0.05]}  # optional: sensor bias values per key of a scenario's bias
  noise: {ca50_meas_std: [0.0, 0.5]}   # optional: per key of a scenario's noise, CAD
  faults: [[], [{type: drop, message: COMBUSTION, probability: 0.1}]]   # optional: fault sets
draws:                          # `count` random runs, each run once with every law listed (paired)
  count: 50
  seed: 1                       # the draws depend only on this seed
  scenarios: [../scenarios/case1.yaml]   # one picked at random per draw
  laws: [all]
  engines: [maxxforce13, worn-injectors]  # optional: one picked at random per draw
  bias: {pim_bar: [-0.1, 0.1], tim_K: [-5, 5]}   # optional: uniform over [low, high] per key
  noise: {ca50_meas_std: [0.0, 1.0]}             # optional: uniform over [low, high]
  faults: [[], [...]]           # optional: one fault set picked at random per draw
```

Bias and noise keys and their ranges are the scenario file's (:class:`emulator.scenario.Bias`,
:class:`emulator.scenario.Noise`); a run's values replace the scenario's own for the keys named, and its
faults are added to the scenario's. A draw's plant seed is drawn too.

Every run is checked before anything runs (the scenario as the emulator would read it, the engine, the
law); a bad campaign file is one :class:`CampaignError` line naming the file and the key.
A run's identity (:attr:`RunParams.run_id`) is a stable hash of its parameters and of the contents of
the files it reads (scenario, drive cycle, engine, model), so a resumed campaign skips exactly the runs
it has already done.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import engines
from bench.nodes import LAW_NAMES
from common.config import Bounds, Invalid, load_file, param
from common.yamlfile import read_yaml
from emulator.scenario import Bias, Noise, ScenarioError, parse_scenario

__all__ = ["Campaign", "CampaignError", "RunParams", "load_campaign", "plan_runs"]

SEED_MAX = 2**31 - 1
#: The sensor-bias and noise keys a run may set, and their envelopes (the scenario file's).
BIAS_LIMITS: dict[str, Bounds] = {f.name: f.metadata["common.config"].bounds for f in fields(Bias)}
NOISE_LIMITS: dict[str, Bounds] = {f.name: f.metadata["common.config"].bounds for f in fields(Noise)}


class CampaignError(ValueError):
    """A campaign file is malformed or names a run that cannot run; one line for the user."""


def _check_laws(laws: tuple[str, ...]) -> None:
    for i, law in enumerate(laws):
        if law != "all" and law not in LAW_NAMES:
            raise Invalid(f"laws[{i}]", f"expected one of {', '.join(LAW_NAMES)} or all, got {law!r}")


def _check_values(name: str, table: dict[str, tuple[float, ...]], limits: dict[str, Bounds]) -> None:
    for key, values in table.items():
        if key not in limits:
            raise Invalid(f"{name}.{key}", f"unknown key; allowed: {', '.join(limits)}")
        for i, value in enumerate(values):
            limits[key].check(f"{name}.{key}[{i}]", value)


@dataclass(frozen=True)
class Matrix:
    """Every combination of the lists (see the module docstring)."""

    scenarios: tuple[str, ...] = param(length=(1, 10_000))
    laws: tuple[str, ...] = param(length=(1, 64))
    engines: tuple[str, ...] = param(length=(0, 1000), default=())
    seeds: tuple[int, ...] = param(0, SEED_MAX, length=(1, 100_000), default=(0,))
    bias: dict[str, tuple[float, ...]] = field(default_factory=dict)
    noise: dict[str, tuple[float, ...]] = field(default_factory=dict)
    faults: tuple[tuple[Any, ...], ...] = param(length=(1, 1000), default=((),))

    def validate(self) -> None:
        _check_laws(self.laws)
        _check_values("bias", self.bias, BIAS_LIMITS)
        _check_values("noise", self.noise, NOISE_LIMITS)
        for name, table in (("bias", self.bias), ("noise", self.noise)):
            for key, values in table.items():
                if not values:
                    raise Invalid(f"{name}.{key}", "expected a non-empty list of values")


@dataclass(frozen=True)
class Draws:
    """``count`` seeded random runs, each with every law listed (see the module docstring)."""

    count: int = param(1, 1_000_000)
    scenarios: tuple[str, ...] = param(length=(1, 10_000))
    laws: tuple[str, ...] = param(length=(1, 64))
    seed: int = param(0, SEED_MAX, default=0)
    engines: tuple[str, ...] = param(length=(0, 1000), default=())
    bias: dict[str, tuple[float, float]] = field(default_factory=dict)
    noise: dict[str, tuple[float, float]] = field(default_factory=dict)
    faults: tuple[tuple[Any, ...], ...] = param(length=(1, 1000), default=((),))

    def validate(self) -> None:
        _check_laws(self.laws)
        _check_values("bias", self.bias, BIAS_LIMITS)
        _check_values("noise", self.noise, NOISE_LIMITS)
        for name, table in (("bias", self.bias), ("noise", self.noise)):
            for key, (lo, hi) in table.items():
                if lo > hi:
                    raise Invalid(f"{name}.{key}", f"expected [low, high] with low <= high, got {[lo, hi]}")


@dataclass(frozen=True)
class Campaign:
    """A campaign file as written (see the module docstring)."""

    name: str
    matrix: Matrix | None = None
    draws: Draws | None = None
    duration_s: float | None = param(0.1, 36000.0, "s", default=None)
    model: str | None = None
    description: Any = None

    def validate(self) -> None:
        if not self.name.strip():
            raise Invalid("name", f"expected a non-empty string, got {self.name!r}")
        if self.matrix is None and self.draws is None:
            raise Invalid("", "expected a matrix, draws or both (neither is given)")


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class RunParams:
    """One run of a campaign: what it runs, and the files it needs as text (a worker may be another
    machine). ``files`` maps a file name to its text: ``scenario.yaml`` (the scenario with the run's
    bias, noise and faults), and ``drive_cycle.csv``, ``engine.yaml``, ``model.yaml`` when used.

    :param engine: a shipped engine's name, ``"engine.yaml"`` (a file in ``files``) or ``None`` (the default).
    """

    index: int
    scenario_file: str  #: as the campaign names it
    scenario: str  #: the scenario's name
    law: str
    engine: str | None
    seed: int
    bias: dict[str, float]
    noise: dict[str, float]
    faults: tuple[Any, ...]
    duration_s: float | None
    files: dict[str, str] = field(repr=False)
    draw: int | None = None  #: the draw's number (runs of one draw differ only in the law)
    engine_label: str = ""  #: the engine as the campaign or the scenario names it (the table's column)

    @property
    def run_id(self) -> str:
        """16 hex digits: a hash of the parameters and of every file's text (stable across machines)."""
        identity = {
            "law": self.law, "engine": self.engine, "seed": self.seed, "duration_s": self.duration_s,
            "files": {name: _digest(text) for name, text in sorted(self.files.items())},
        }  # fmt: skip
        return _digest(json.dumps(identity, sort_keys=True))[:16]

    def job(self) -> dict[str, Any]:
        """What a worker needs (:func:`bench.campaign.runner.run_job`)."""
        return {
            "run_id": self.run_id, "scenario": self.scenario, "law": self.law, "engine": self.engine,
            "seed": self.seed, "duration_s": self.duration_s, "files": dict(self.files),
        }  # fmt: skip

    def columns(self) -> dict[str, Any]:
        """The run's columns in the results table (every bias and noise key, so all rows agree)."""
        out: dict[str, Any] = {
            "run_id": self.run_id, "run": self.index, "draw": self.draw, "scenario": self.scenario,
            "scenario_file": self.scenario_file, "law": self.law,
            "engine": self.engine_label or self.engine or engines.DEFAULT,
            "seed": self.seed,
        }  # fmt: skip
        out |= {f"bias_{k}": float(self.bias.get(k, 0.0)) for k in BIAS_LIMITS}
        out |= {f"noise_{k}": float(self.noise.get(k, 0.0)) for k in NOISE_LIMITS}
        out["faults"] = json.dumps(list(self.faults), sort_keys=True) if self.faults else ""
        return out


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file (the file alone; :func:`plan_runs` checks every run).

    :raises CampaignError: one line naming the file and the key.
    """
    return load_file(Campaign, path, what="campaign file", error=CampaignError)


class _Files:
    """Reads each input file once; every error is a :class:`CampaignError` naming the campaign key."""

    def __init__(self, campaign_path: Path, model: str | None) -> None:
        self.root = campaign_path.parent
        self.source = str(campaign_path)
        self._scenarios: dict[str, tuple[dict[str, Any], str, dict[str, str], str | None]] = {}
        self._engines: dict[str, tuple[str | None, dict[str, str]]] = {}
        self.model_files: dict[str, str] = {}
        if model is not None:
            path = self.root / model
            try:
                self.model_files = {"model.yaml": path.read_text(encoding="utf-8")}
            except OSError as exc:
                raise CampaignError(f"{self.source}: model: {path}: cannot read: {exc.strerror}") from None

    def scenario(self, name: str, where: str) -> tuple[dict[str, Any], str, dict[str, str], str | None]:
        """(the scenario's mapping, its path, the drive cycle as ``{"drive_cycle.csv": text}`` or {}, the
        drive cycle's path or ``None``)."""
        if name not in self._scenarios:
            path = self.root / name
            try:
                data = read_yaml(path, "scenario file", ScenarioError)
                parse_scenario(data, str(path))
            except ScenarioError as exc:
                raise CampaignError(f"{self.source}: {where}: {exc}") from None
            extra: dict[str, str] = {}
            cycle = None
            if data.get("drive_cycle"):
                cycle = str(path.parent / data["drive_cycle"])
                extra["drive_cycle.csv"] = Path(cycle).read_text(encoding="utf-8")
                data["drive_cycle"] = "drive_cycle.csv"
            self._scenarios[name] = (data, str(path), extra, cycle)
        return self._scenarios[name]

    def engine(self, name: str | None, relative_to: Path, where: str) -> tuple[str | None, dict[str, str]]:
        """(``--engine`` as a worker gives it, the file it needs): a shipped name as is, a file merged."""
        if name is None or name in engines.names():
            return name, {}
        key = str((relative_to / name).resolve())
        if key not in self._engines:
            from emulator.config import EngineFileError, load_engine_file

            try:
                load_engine_file(key)
                _, data = engines.read_engine_data(key)
            except (EngineFileError, engines.EngineFileError) as exc:
                raise CampaignError(f"{self.source}: {where}: {exc}") from None
            self._engines[key] = ("engine.yaml", {"engine.yaml": yaml.safe_dump(data, sort_keys=False)})
        return self._engines[key]


def _run(
    files: _Files, index: int, where: str, scenario_file: str, law: str, engine: str | None, seed: int,
    bias: dict[str, float], noise: dict[str, float], faults: tuple[Any, ...], duration_s: float | None,
    draw: int | None,
) -> RunParams:  # fmt: skip
    base, path, extra, cycle = files.scenario(scenario_file, where)
    data = copy.deepcopy(base)
    label = str(engine if engine is not None else data.get("engine") or engines.DEFAULT)
    if engine is None and data.get("engine") is not None:
        engine_name, engine_files = files.engine(data["engine"], Path(path).parent, f"{where}: engine")
    else:
        engine_name, engine_files = files.engine(engine, files.root, f"{where}: engine")
    data.pop("engine", None)
    data.pop("seed", None)  # the run's seed is given to the emulator (--seed)
    data["bias"] = {**(data.get("bias") or {}), **bias}
    data["noise"] = {**(data.get("noise") or {}), **noise}
    data["faults"] = list(data.get("faults") or ()) + list(faults)
    text = yaml.safe_dump(data, sort_keys=False)
    check = dict(data, drive_cycle=cycle) if cycle else data
    try:
        parse_scenario(check, f"{path} with bias {bias}, noise {noise}, faults {list(faults)}")
    except ScenarioError as exc:
        raise CampaignError(f"{files.source}: {where}: {exc}") from None
    return RunParams(
        index, scenario_file, str(data["name"]), law, engine_name, seed, dict(bias), dict(noise),
        tuple(faults), duration_s, {"scenario.yaml": text, **extra, **engine_files, **files.model_files},
        draw, label,
    )  # fmt: skip


def _laws(laws: tuple[str, ...]) -> list[str]:
    out: list[str] = []
    for law in laws:
        for name in LAW_NAMES if law == "all" else (law,):
            if name not in out:
                out.append(name)
    return out


def _matrix_runs(files: _Files, m: Matrix, duration_s: float | None, start: int) -> list[RunParams]:
    bias_keys, noise_keys = list(m.bias), list(m.noise)
    bias_grid = [dict(zip(bias_keys, v, strict=True)) for v in _product([m.bias[k] for k in bias_keys])]
    noise_grid = [dict(zip(noise_keys, v, strict=True)) for v in _product([m.noise[k] for k in noise_keys])]
    runs: list[RunParams] = []
    for si, scenario in enumerate(m.scenarios):
        for engine in m.engines or (None,):
            for seed in m.seeds:
                for bias in bias_grid:
                    for noise in noise_grid:
                        for faults in m.faults:
                            for law in _laws(m.laws):
                                where = f"matrix.scenarios[{si}]"
                                runs.append(_run(files, start + len(runs), where, scenario, law, engine, seed,
                                                 bias, noise, faults, duration_s, None))  # fmt: skip
    return runs


def _product(lists: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
    out: list[tuple[float, ...]] = [()]
    for values in lists:
        out = [prev + (float(v),) for prev in out for v in values]
    return out


def _draw_runs(files: _Files, d: Draws, duration_s: float | None, start: int) -> list[RunParams]:
    rng = np.random.default_rng(d.seed)
    runs: list[RunParams] = []
    for k in range(d.count):
        si = int(rng.integers(len(d.scenarios)))
        engine = d.engines[int(rng.integers(len(d.engines)))] if d.engines else None
        seed = int(rng.integers(0, SEED_MAX))
        bias = {key: round(float(rng.uniform(lo, hi)), 6) for key, (lo, hi) in d.bias.items()}
        noise = {key: round(float(rng.uniform(lo, hi)), 6) for key, (lo, hi) in d.noise.items()}
        faults = d.faults[int(rng.integers(len(d.faults)))]
        for law in _laws(d.laws):
            where = f"draws.scenarios[{si}]"
            runs.append(_run(files, start + len(runs), where, d.scenarios[si], law, engine, seed, bias, noise,
                             faults, duration_s, k))  # fmt: skip
    return runs


def plan_runs(campaign: Campaign, path: str | Path) -> list[RunParams]:
    """Every run of the campaign in a fixed order (matrix first, then draws), each checked.

    :raises CampaignError: a scenario, engine, model or run that cannot run, naming the key; two runs
        with the same parameters.
    """
    files = _Files(Path(path), campaign.model)
    runs: list[RunParams] = []
    if campaign.matrix is not None:
        runs += _matrix_runs(files, campaign.matrix, campaign.duration_s, 0)
    if campaign.draws is not None:
        runs += _draw_runs(files, campaign.draws, campaign.duration_s, len(runs))
    seen: dict[str, int] = {}
    for run in runs:
        if run.run_id in seen:
            raise CampaignError(
                f"{path}: runs {seen[run.run_id]} and {run.index} are the same run ({run.scenario}, "
                f"{run.law}, seed {run.seed}); every run must differ in something"
            )
        seen[run.run_id] = run.index
    return runs


def reproduce_files(run: RunParams, directory: Path) -> Path:
    """Write the run's files into ``directory`` (for the report's reproduce command); the scenario path."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in run.files.items():
        (directory / name).write_text(text, encoding="utf-8")
    return directory / "scenario.yaml"


def is_number(value: Any) -> bool:
    """A real number (not a bool, not NaN) -- what the report plots."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)

