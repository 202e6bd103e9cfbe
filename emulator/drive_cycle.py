"""Drive cycles: scenario setpoints from a time series (CSV), linearly interpolated at any resolution.

A scenario names the file with ``drive_cycle: FILE.csv`` (relative to the scenario file). The file::

    # comment lines start with '#' (say where the cycle comes from)
    t,speed_rpm,boost_bar,phi,egr,ca50_ref
    0,1200,1.5,0.6,0.2,8
    0.5,1210,1.52,0.61,0.2,8
    ...

- ``t`` (s of simulated time) starts at 0 and increases strictly; rows may be at any spacing.
- the other columns are setpoint keys of the scenario (:data:`emulator.scenario.SETPOINT_KEYS`: speed_rpm
  rpm, charge_temp_K K, boost_bar bar absolute, phi -, egr fraction, ca50_ref CAD aTDC), each inside the
  same envelope as a ``setpoints`` entry; at least one of them.
- between rows each column is interpolated linearly; before the first and after the last row it holds.

The columns of the cycle replace those keys of the scenario's ``setpoints`` at every time; keys the
cycle does not carry follow the ``setpoints`` as usual.
"""

from __future__ import annotations

import bisect
import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from common.config import Bounds

__all__ = ["DriveCycle", "DriveCycleError", "load_drive_cycle"]


class DriveCycleError(ValueError):
    """A drive-cycle file is missing or malformed; one line naming the file, the row and the column."""


@dataclass(frozen=True, eq=False)
class DriveCycle:
    """A loaded cycle: ``t_s`` (s, strictly increasing from 0) and one value list per column key."""

    source: str
    t_s: tuple[float, ...]
    columns: dict[str, tuple[float, ...]]

    @property
    def end_s(self) -> float:
        """Time of the last row (s)."""
        return self.t_s[-1]

    def at(self, t_s: float) -> dict[str, float]:
        """Every column at simulated time ``t_s`` (s), interpolated linearly, held outside the file."""
        times = self.t_s
        if t_s <= times[0]:
            return {k: v[0] for k, v in self.columns.items()}
        if t_s >= times[-1]:
            return {k: v[-1] for k, v in self.columns.items()}
        i = bisect.bisect_right(times, t_s)
        t0, t1 = times[i - 1], times[i]
        w = (t_s - t0) / (t1 - t0)
        return {k: v[i - 1] + (v[i] - v[i - 1]) * w for k, v in self.columns.items()}


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DriveCycleError(f"{where}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise DriveCycleError(f"{where}: expected a finite number, got {text!r}")
    return value


def load_drive_cycle(path: str | Path, limits: Mapping[str, Bounds]) -> DriveCycle:
    """Read and check a drive-cycle CSV (see the module docstring).

    :param limits: the allowed setpoint keys and the envelope of each (the scenario's).
    :raises DriveCycleError: missing file, no header, unknown or repeated column, bad number, time
        not increasing, value outside its envelope.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise DriveCycleError(f"{p}: cannot read the drive cycle: {exc.strerror or exc}") from None
    numbered = enumerate(text.splitlines(), 1)
    lines = [(n, line) for n, line in numbered if line.strip() and not line.startswith("#")]
    if not lines:
        raise DriveCycleError(f"{p}: no header row (expected t and setpoint keys: {', '.join(limits)})")
    rows = list(csv.reader(line for _, line in lines))
    header = [h.strip() for h in rows[0]]
    keys = header[1:]
    if header[:1] != ["t"]:
        raise DriveCycleError(f"{p}: line {lines[0][0]}: expected the first column t (s), got {header[:1]}")
    for key in keys:
        if key not in limits:
            raise DriveCycleError(f"{p}: column {key!r}: unknown; allowed: {', '.join(limits)}")
    if not keys or len(set(keys)) != len(keys):
        allowed = ", ".join(limits)
        raise DriveCycleError(f"{p}: expected t and distinct setpoint keys ({allowed}), got {header}")
    times: list[float] = []
    values: dict[str, list[float]] = {k: [] for k in keys}
    for (line_no, _), row in zip(lines[1:], rows[1:], strict=True):
        if len(row) != len(header):
            raise DriveCycleError(f"{p}: line {line_no}: expected {len(header)} values, got {len(row)}")
        t = _number(row[0], f"{p}: line {line_no}: t")
        if (times and t <= times[-1]) or (not times and t != 0.0):
            want = f"a time after {times[-1]:g} s" if times else "0 for the first row"
            raise DriveCycleError(f"{p}: line {line_no}: t: expected {want}, got {row[0]!r}")
        times.append(t)
        for key, cell in zip(keys, row[1:], strict=True):
            where = f"{p}: line {line_no}: {key}"
            value = _number(cell, where)
            if not limits[key].contains(value):
                raise DriveCycleError(f"{where}: expected {limits[key].describe()}, got {cell.strip()!r}")
            values[key].append(value)
    if len(times) < 2:
        raise DriveCycleError(f"{p}: expected at least 2 rows after the header, got {len(times)}")
    return DriveCycle(str(p), tuple(times), {k: tuple(v) for k, v in values.items()})
