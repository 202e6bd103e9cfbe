"""The engine ECU's diagnosis: which DTCs of the table (``dbc/dtc.yaml``) its state sets.

Sampled when the J1939 services are about to send (DM1 once a second, or a request):

- sensors (SPN from the DBC signal attribute ``SPN``), from the faults the emulator injects on its
  own frames: ``stuck`` while a ``signal`` fault holds a signal stuck; ``out_of_range_high``/``_low``
  while a ``signal`` fault drives a signal to its DBC limit; ``stale`` while a ``stop`` (or a
  ``drop`` with probability 1) fault keeps the sensor's frame off the bus;
- ``soi_cmd_timeout`` per cylinder while its last injection had no valid command (held last valid),
  ``base_map`` per cylinder while it runs its base map;
- ``soi_cmd_e2e`` on every SOI_CMD the E2E check rejected since the last sample (an event);
- ``misfire`` per cylinder on a fuelled cycle that did not burn (an event).
"""

from __future__ import annotations

from collections.abc import Mapping

from dbc import Codec
from j1939 import Diagnostics, DtcTable

from .faults import FaultInjector, FaultKind

E2E_REASONS = ("crc", "counter_repeat", "counter_jump", "hysteresis")


def signal_spns(codec: Codec) -> dict[tuple[str, str], int]:
    """(message, signal) -> SPN of every DBC signal with an ``SPN`` attribute."""
    out = {}
    for message in codec.database.messages:
        for signal in message.signals:
            attrs = signal.dbc.attributes if signal.dbc else {}
            if "SPN" in attrs and int(attrs["SPN"].value) > 0:
                out[(message.name, signal.name)] = int(attrs["SPN"].value)
    return out


class EngineDiagnosis:
    """Turns the engine node's state into DTC conditions on a :class:`j1939.Diagnostics`."""

    def __init__(self, codec: Codec, table: DtcTable, diagnostics: Diagnostics,
                 faults: FaultInjector | None, cylinders: tuple[int, ...]) -> None:  # fmt: skip
        self.table = table
        self.diagnostics = diagnostics
        self.faults = faults
        self.cylinders = cylinders
        self.spns = signal_spns(codec)
        self._limits = {
            (m.name, s.name): (s.minimum, s.maximum) for m in codec.database.messages for s in m.signals
        }
        self._at_limit: dict[tuple[str, str], int] = {}  #: +1 at the maximum, -1 at the minimum
        self._e2e_rejected = 0
        self.misfires: set[int] = set()  #: cylinders that misfired since the last sample

    def sent(self, name: str, values: Mapping[str, float], t_s: float) -> None:
        """A frame's values after the injected faults (only called when faults are configured)."""
        assert self.faults is not None
        for fault in self.faults.faults:
            if fault.kind is FaultKind.SIGNAL and fault.message == name and fault.signal in values:
                key = (name, fault.signal)
                lo, hi = self._limits[key]
                value = values[fault.signal]
                self._at_limit[key] = 1 if value >= hi else -1 if value <= lo else 0

    def update(self, now: float, t_s: float, misses_in_row: Mapping[int, int], on_base_map: set[int],
               rejections: Mapping[str, int]) -> None:  # fmt: skip
        """Sample the conditions at J1939 time ``now`` (simulated time ``t_s``)."""
        diag, engine, sensor = self.diagnostics, self.table.engine, self.table.sensor
        for cylinder in self.cylinders:
            base = cylinder in on_base_map
            diag.set(engine.base_map, base, now, cylinder=cylinder)
            diag.set(engine.soi_cmd_timeout, misses_in_row[cylinder] > 0 and not base, now, cylinder=cylinder)
            if cylinder in self.misfires:
                diag.event(engine.misfire, now, cylinder=cylinder)
        self.misfires.clear()
        e2e = sum(rejections.get(reason, 0) for reason in E2E_REASONS)
        if e2e > self._e2e_rejected:
            diag.event(engine.soi_cmd_e2e, now)
        self._e2e_rejected = e2e
        if self.faults is None:
            return
        stuck: set[int] = set()
        stale: set[int] = set()
        driven: set[tuple[str, str]] = set()  #: signals a signal fault acts on now
        for fault in self.faults.faults:
            if not fault.active(t_s):
                continue
            if fault.kind is FaultKind.SIGNAL:
                driven.add((fault.message, fault.signal or ""))
                spn = self.spns.get((fault.message, fault.signal or ""))
                if fault.stuck and spn is not None:
                    stuck.add(spn)
            elif fault.kind is FaultKind.STOP or (fault.kind is FaultKind.DROP and fault.probability >= 1):
                stale |= {spn for (m, _), spn in self.spns.items() if m == fault.message}
        faulted = {f.message for f in self.faults.faults}
        for (message, signal), spn in self.spns.items():
            if message not in faulted:
                continue
            diag.set(sensor.stuck, spn in stuck, now, spn=spn)
            diag.set(sensor.stale, spn in stale, now, spn=spn)
            limit = self._at_limit.get((message, signal), 0) if (message, signal) in driven else 0
            diag.set(sensor.out_of_range_high, limit > 0, now, spn=spn)
            diag.set(sensor.out_of_range_low, limit < 0, now, spn=spn)
