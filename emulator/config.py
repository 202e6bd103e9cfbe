"""The engine configuration file: the plant's parameters plus the ECU's ``ecu:`` section.

``--engine NAME|FILE`` takes a shipped engine's name (``engines/``: the default ``maxxforce13`` and
its variants) or a file: a complete engine file (every plant key is required, unknown keys are
errors) or a variant that names a ``base`` and states what differs (see :mod:`engines`), with an
optional ``ecu:`` mapping (see :class:`emulator.ecu.EcuConfig`).

Each value has its range next to its field; :func:`check_plant_runs` then tries the plant itself at
the scenario's operating points, so values that are each allowed but cannot run together are an input
error before any bus opens, not a failure after it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

from common.text import single_line
from engines import EngineFileError, read_engine_data

from .ecu import EcuConfig, EcuConfigError, parse_ecu_config
from .plant import Engine, EngineConfig, Targets
from .plant.config import parse_engine_config
from .plant.errors import PlantConfigError

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["DRY_RUN_POINTS", "DRY_RUN_S", "EngineFileError", "check_plant_runs", "load_engine_file"]

DRY_RUN_S = 3.0  #: simulated time the air path runs at each operating point of the dry run, s
DRY_RUN_STEPS = 6  #: combustion events per cylinder at each operating point of the dry run
DRY_RUN_POINTS = 8  #: the dry run tries at most this many of the scenario's setpoints


def load_engine_file(engine: str | Path | None = None) -> tuple[EngineConfig, EcuConfig]:
    """Read the plant configuration and the ECU settings of an engine (the default if ``None``).

    :param engine: a shipped engine's name or a path to an engine file.
    :raises EngineFileError: missing file, bad YAML, or a bad key (message names file and key).
    """
    source, data = read_engine_data(engine)
    try:
        ecu = parse_ecu_config(data.pop("ecu", None), source)
        plant = parse_engine_config(data)
    except EcuConfigError as exc:
        raise EngineFileError(str(exc)) from None
    except PlantConfigError as exc:
        raise EngineFileError(f"{source}: {exc}") from None
    return plant, ecu


def check_plant_runs(plant: EngineConfig, ecu: EcuConfig, scenario: Scenario, source: str) -> None:
    """Dry-run the plant on a copy: at each of the scenario's first :data:`DRY_RUN_POINTS` setpoints,
    :data:`DRY_RUN_STEPS` times one combustion per cylinder (at the ECU's base SOI, then at either end
    of its SOI window, in turn) and the air path for
    a part of :data:`DRY_RUN_S`; every result must be finite. Takes about 20-30 ms per point (the air
    path costs about 2.5 ms per simulated second, a combustion event about 0.1 ms).

    :param source: names the engine in the message.
    :raises EngineFileError: ``"<source>: the plant cannot run with these values at setpoint N (t = T s):
        <what failed>"``.
    """
    point = "setpoint 0 (t = 0 s)"
    try:
        engine = Engine(plant)
        for index, entry in enumerate(scenario.setpoints[:DRY_RUN_POINTS]):
            point = f"setpoint {index} (t = {entry.t_s:g} s)"
            targets = scenario.targets_at(entry.t_s)
            engine.set_targets(Targets(**{f.name: targets[f.name] for f in dataclasses.fields(Targets)}))
            base = ecu.base_soi_at(targets["speed_rpm"], targets["boost_bar"])
            sois = (base, *ecu.soi_window_cad)  # whatever a controller commands lies in the window
            for step in range(DRY_RUN_STEPS):  # fueled, as in a run: the combustion sets the air path's fuel
                soi = sois[step % len(sois)]
                results = [engine.combust(c, soi) for c in range(1, plant.geometry.n_cyl + 1)]
                engine.advance(DRY_RUN_S / DRY_RUN_STEPS)
            sensed = dataclasses.astuple(engine.sensors())
            values = [v for r in results for v in (r.ca50_cad, r.imep_bar, r.p_max_bar) if v is not None]
            bad = [v for v in (*values, *sensed) if isinstance(v, float) and not math.isfinite(v)]
            if bad:
                raise ArithmeticError(f"a non-finite result ({bad[0]!r})")
    except Exception as exc:  # whatever the plant raises on these values is an input error here
        text = single_line(str(exc), 120) or type(exc).__name__
        raise EngineFileError(f"{source}: the plant cannot run with these values at {point}: "
                              f"{type(exc).__name__}: {text}") from None  # fmt: skip
