"""The DTC table (``dbc/dtc.yaml``): which SPN, FMI and lamp each fault of the nodes sets (J1939-73).

One file, read with :mod:`common.config` (typed, frozen, ranges next to the fields). Sensor DTCs
take their SPN from the DBC (signal attribute ``SPN``), every other entry names its own.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from common.config import Invalid, load_file, param

MAX_SPN = (1 << 19) - 1  #: SPNs are 19 bits
PROPRIETARY_SPNS = range(516096, MAX_SPN + 1)


class DtcTableError(ValueError):
    """The DTC table file is malformed; the text names the file and the key."""


class Lamp(enum.Enum):
    """The DM1 lamp a DTC lights (byte 0: bits 7-6 MIL, 5-4 red stop, 3-2 amber warning, 1-0 protect)."""

    AMBER = "amber"
    RED = "red"
    MIL = "mil"
    PROTECT = "protect"


@dataclass(frozen=True)
class DtcEntry:
    """One row of the table (see ``dbc/dtc.yaml`` for the meaning of each key)."""

    fmi: int = param(0, 31)
    lamp: Lamp = Lamp.AMBER
    spn: int | None = param(1, MAX_SPN, default=None)
    per_cylinder: bool = False
    hold_s: float = param(0.0, 3600.0, "s", default=0.0)
    text: str = ""

    def spn_for(self, cylinder: int | None = None, spn: int | None = None) -> int:
        """The SPN of this DTC: ``spn`` (a sensor's, from the DBC), else the entry's (plus
        ``cylinder - 1`` for a per-cylinder entry)."""
        if spn is not None:
            return spn
        assert self.spn is not None, "a DTC without an SPN needs the sensor's"
        if self.per_cylinder:
            assert cylinder is not None, "a per-cylinder DTC needs its cylinder"
            return self.spn + cylinder - 1
        return self.spn


@dataclass(frozen=True)
class SensorDtcs:
    """Faults of a measured signal (the SPN is the signal's, from the DBC)."""

    stuck: DtcEntry
    out_of_range_high: DtcEntry
    out_of_range_low: DtcEntry
    stale: DtcEntry


@dataclass(frozen=True)
class EngineDtcs:
    """The engine ECU's own faults."""

    soi_cmd_timeout: DtcEntry
    base_map: DtcEntry
    soi_cmd_e2e: DtcEntry
    misfire: DtcEntry


@dataclass(frozen=True)
class ControllerDtcs:
    """The combustion-phasing controller's faults."""

    ca50_stale: DtcEntry
    sensors_stale: DtcEntry
    combustion_e2e: DtcEntry


@dataclass(frozen=True)
class DtcTable:
    """The whole table: ``sensor``, ``engine`` and ``controller`` sections."""

    sensor: SensorDtcs
    engine: EngineDtcs
    controller: ControllerDtcs

    def validate(self) -> None:
        """Sensor rows take the DBC's SPN; every other row names an SPN (not two the same)."""
        for key in ("stuck", "out_of_range_high", "out_of_range_low", "stale"):
            if getattr(self.sensor, key).spn is not None:
                raise Invalid(f"sensor.{key}.spn", "expected none (a sensor's SPN is its DBC attribute SPN)")
        seen: dict[tuple[int, int], str] = {}
        for section in ("engine", "controller"):
            group = getattr(self, section)
            for key in group.__dataclass_fields__:
                entry: DtcEntry = getattr(group, key)
                if entry.spn is None:
                    raise Invalid(f"{section}.{key}.spn", "missing (every non-sensor DTC names its SPN)")
                for cylinder in range(1, 7 if entry.per_cylinder else 2):
                    code = (entry.spn_for(cylinder), entry.fmi)
                    if code in seen:
                        raise Invalid(f"{section}.{key}", f"expected a DTC of its own, got {seen[code]}'s")
                    seen[code] = f"{section}.{key}"


def default_path() -> Path:
    """The shipped table, ``dbc/dtc.yaml``."""
    return Path(str(resources.files("dbc") / "dtc.yaml"))


def load_dtc_table(path: str | Path | None = None) -> DtcTable:
    """Read a DTC table (the shipped one when ``None``).

    :raises DtcTableError: unreadable file, bad YAML, unknown/missing key, value out of range.
    """
    return load_file(DtcTable, path or default_path(), what="DTC table", error=DtcTableError)
