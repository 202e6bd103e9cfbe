"""The engine CAN node: one scheduler for every frame, SOI command intake, realtime and lockstep.

Simulated time ``t`` (s) is the plant's clock. In *realtime* mode the node sleeps (receiving) until
the wall-clock instant of each event, ``wall0 + t / time_scale``: a latch at that instant, any
other event a little before it, its frames then sent at the instant (:mod:`emulator.txpath`). In
*lockstep* mode it never sleeps, except before a cylinder's injection is latched, where it waits (bounded by
``EcuConfig.lockstep_wait_s``) for that cylinder's SOI_CMD of that cycle; a miss is treated exactly
as in realtime. Lockstep results depend only on the seed as long as no wait runs out: once a
cylinder is on its base map (its controller silent for ``cmd_timeout_cycles``) the node stops
waiting for it, and when commands come back the first ones may race the latch.

Events are the DBC cycle times of the cyclic messages (absolute deadlines, no drift, staggered by
1 ms per message) and, per firing slot, the SOI latch, the combustion at TDC and the COMBUSTION
report at EVO (:mod:`emulator.crank`). The crank angle advances with the imposed engine speed.

The receive path is bounded per scheduler tick, so a flood cannot delay the schedule: realtime
reads until the event's deadline but starts no frame it could not finish by then (a running cost
estimate); a tick with no time to read at all reads :data:`RX_LATE_MAX` frames late. Foreign
frames beyond :data:`FOREIGN_LOG_PER_TICK` a tick are shed (counted ``frames_shed``, not logged).

Why not the kernel broadcast manager: every cyclic frame's content changes from period to period
(plant values, counters) and lockstep needs simulated time, so one user-space deadline scheduler
serves both modes; realtime lateness is measured and reported instead.
"""

from __future__ import annotations

import copy
import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import can

from common.stats import percentiles_ms
from dbc import Codec
from j1939 import DtcTable
from j1939.config import J1939Config
from transport import ResilientBus

from . import crank
from .ecu import EcuConfig
from .faults import FaultInjector
from .frames import CYCLIC_MESSAGES, FrameBuilder, SoiSource
from .intake import SoiIntake
from .netservices import EngineServices
from .plant import CombustionResult, Engine, Targets
from .rxpath import ReceivePath, SimMode
from .scenario import Scenario
from .txpath import PREPARE_LEAD_S, Queued, TransmitPath, polling_windows

SILENT_WAIT_S = 0.05  #: lockstep: the wait for a command while the controller counts as silent, s
FOREIGN_LOG_PER_TICK = 32  #: foreign frames handled (logged) per scheduler tick; more are shed


@dataclass
class _Latched:
    soi_cad: float
    source: SoiSource
    fueled: bool
    result: CombustionResult | None = None


@dataclass
class NodeStats:
    sent: Counter[str] = field(default_factory=Counter)
    received: Counter[str] = field(default_factory=Counter)
    foreign_frames: int = 0
    frames_shed: int = 0
    missed_commands: Counter[int] = field(default_factory=Counter)
    lateness_cyclic_s: list[float] = field(default_factory=list)
    lateness_combustion_s: list[float] = field(default_factory=list)
    loop_latency_s: list[float] = field(default_factory=list)
    lockstep_wait_s: float = 0.0


class EngineNode(ReceivePath, TransmitPath, EngineServices):
    """Runs a scenario on the plant and the bus.

    :param bus: the transport (faults of the interface are absorbed by :class:`ResilientBus`).
    :param listener: optional python-can listener (a log writer) that sees every frame sent and
        received, stamped with simulated time.
    :param stop: set it to stop the run early (signal handlers do).
    """

    def __init__(
        self,
        bus: ResilientBus,
        codec: Codec,
        engine: Engine,
        scenario: Scenario,
        ecu: EcuConfig,
        *,
        mode: SimMode = SimMode.LOCKSTEP,
        time_scale: float = 1.0,
        duration_s: float | None = None,
        listener: can.Listener | None = None,
        stop: threading.Event | None = None,
        clock: Callable[[], float] = time.perf_counter,
        progress: Callable[[float, float], None] | None = None,
        faults: FaultInjector | None = None,
        j1939: J1939Config | None = None,
        dtc_table: DtcTable | None = None,
    ) -> None:
        self.bus = bus
        self.codec = codec
        self.engine = engine
        self.scenario = scenario
        self.ecu = ecu
        self.mode = mode
        self.time_scale = time_scale
        self.duration_s = scenario.duration_s if duration_s is None else duration_s
        self.listener = listener
        self.stop = stop or threading.Event()
        self.clock = clock
        self.progress = progress
        self.faults = faults
        self.frames = FrameBuilder(codec)
        self.intake = SoiIntake(codec, ecu)
        self.stats = NodeStats()
        self.t = 0.0
        self._theta = 0.0
        self._wall0 = 0.0
        layout = crank.CrankLayout.from_geometry(engine.cfg.geometry)  # the engine file's firing order
        self._schedule = crank.CrankSchedule(ecu.latch_advance_cad, layout)
        self._cylinders = tuple(range(1, layout.n_cyl + 1))
        self._latched: dict[int, _Latched] = {}
        self._next_cycle = {c: 1 for c in self._cylinders}
        self._misses_in_row = {c: 0 for c in self._cylinders}
        self._last_valid: dict[int, float] = {}
        self._last_applied: dict[int, float] = {}
        self._imep = {c: 0.0 for c in self._cylinders}
        self._report_sent_wall: dict[tuple[int, int], float] = {}
        self._cycle = 0
        self._targets: dict[str, float] = {}
        self._txq: list[Queued] = []
        self._controller_silent = False
        self._run_state = 0
        self._foreign_this_tick = 0
        self._command_poll_until = 0.0
        self._release_spin_s, self._command_poll_s = polling_windows()
        self._rx_cost_s = 0.0  #: running estimate of the wall time one received frame costs (realtime)
        periods = {name: codec.spec(name).cycle_time_s for name in CYCLIC_MESSAGES}
        for name, period in periods.items():
            if not period:
                raise ValueError(f"{name}: the DBC gives no GenMsgCycleTime for a cyclic message")
        self._periods: dict[str, float] = periods  # type: ignore[assignment]
        self._due = {name: 0.001 * i for i, name in enumerate(CYCLIC_MESSAGES)}
        self._init_j1939(j1939, dtc_table)

    # -- public ---------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Run until the scenario's duration, or until :attr:`stop` is set; returns the summary."""
        if self.j1939 is not None:
            self._key_on()
        self._apply_targets(0.0)
        if self.mode is SimMode.REALTIME:
            self._warm_up()
        self._wall0 = self.clock()
        last_progress = -1.0
        while not self.stop.is_set():
            speed_rpm = self._targets["speed_rpm"]
            deg_per_s = 6.0 * speed_rpm
            event = self._schedule.peek()
            t_crank = self.t + (event.angle_cad - self._theta) / deg_per_s
            name = min(self._due, key=self._due.__getitem__)
            t_next = min(t_crank, self._due[name])
            if t_next > self.duration_s:
                break
            latch = t_crank <= self._due[name] and event.kind is crank.Kind.LATCH
            self._wait_until(t_next, lead_s=0.0 if latch else PREPARE_LEAD_S)
            if self.stop.is_set():
                break
            self._foreign_this_tick = 0
            self._advance_to(t_next, deg_per_s)
            if self.j1939 is not None:
                self._services()
            if self.faults is not None:
                for delayed_name, delayed in self.faults.due(self.t):
                    if delayed.is_rx:  # a received frame held back: hand it to the engine now
                        self._receive(delayed_name, delayed, self.clock())
                    else:
                        self._transmit(delayed_name, delayed, None)
            if t_crank <= self._due[name]:
                self._schedule.pop()
                self._on_crank(event)
            else:
                self._send_cyclic(name)
                self._due[name] += self._periods[name]
            if self.mode is SimMode.REALTIME and self._txq:
                self._release(t_next)
            if self.progress is not None and self.t - last_progress >= 1.0:
                last_progress = self.t
                self.progress(self.t, self.duration_s)
        self._run_state = 2
        self._flush()
        self._drain()
        return self.summary()

    def _warm_up(self) -> None:
        """Realtime: run the plant's first calls (compiled kernels loaded on first use: up to a few
        hundred ms) on a copy, before the wall clock starts, so they do not open the run late."""
        warm = copy.deepcopy(self.engine)
        warm.advance(0.01)
        for cylinder in self._cylinders[:2]:
            warm.combust(cylinder, self._base_soi(), True)

    def summary(self) -> dict[str, Any]:
        wall = self.clock() - self._wall0
        stats = self.stats
        to_others = self.j1939.stats["to_other_nodes"] if self.j1939 is not None else 0
        return {
            "mode": self.mode.name.lower(),
            "sim_time_s": round(self.t, 6),
            "wall_time_s": round(wall, 3),
            "speedup": round(self.t / wall, 2) if wall > 0 else None,
            "engine_cycles": self._cycle,
            "frames_sent": dict(sorted(stats.sent.items())),
            "frames_received": dict(sorted(stats.received.items())),
            "foreign_frames": stats.foreign_frames + to_others,  # unknown, or addressed to another node
            "frames_shed": stats.frames_shed,
            "commands_accepted": self.intake.accepted,
            "commands_rejected": dict(sorted(self.intake.rejections.items())),
            "command_adjustments": dict(sorted(self.intake.adjustments.items())),
            "missed_commands": {str(k): v for k, v in sorted(stats.missed_commands.items())},
            "base_map_cylinders": [c for c in self._cylinders if self._on_base_map(c)],
            "lateness_ms": {
                "cyclic": percentiles_ms(stats.lateness_cyclic_s),
                "combustion": percentiles_ms(stats.lateness_combustion_s),
            },
            "loop_latency_ms": percentiles_ms(stats.loop_latency_s),
            "lockstep_wait_s": round(stats.lockstep_wait_s, 3),
            "j1939": self.j1939.summary() if self.j1939 is not None else None,
            "faults_applied": dict(sorted(self.faults.applied.items())) if self.faults is not None else {},
            "transport": {
                "send_errors": self.bus.send_errors,
                "recv_errors": self.bus.recv_errors,
                "reopens": self.bus.reopens,
                "frames_malformed": getattr(self.bus, "frames_malformed", 0),
                "last_error": self.bus.last_error,
            },
        }

    def _advance_to(self, t_next: float, deg_per_s: float) -> None:
        dt = t_next - self.t
        if dt > 0:
            self.engine.advance(dt)
            self._theta += deg_per_s * dt
            self.t = t_next
        self._apply_targets(self.t)

    def _apply_targets(self, t_s: float) -> None:
        targets = self.scenario.targets_at(t_s)
        if targets != self._targets:
            self._targets = targets
            self.engine.set_targets(
                Targets(
                    speed_rpm=targets["speed_rpm"],
                    charge_temp_K=targets["charge_temp_K"],
                    boost_bar=targets["boost_bar"],
                    phi=targets["phi"],
                    egr=targets["egr"],
                )
            )

    # -- frames out -------------------------------------------------------------------------------
    def _send(
        self,
        name: str,
        values: dict[str, float],
        key: tuple[int, int] | None = None,
        lateness: list[float] | None = None,
    ) -> None:
        """Encode and queue one frame; ``key`` = (cylinder, cycle) of a COMBUSTION frame, whose actual
        send time starts the loop-latency clock; ``lateness``: in realtime, where the frame's actual
        send time past its deadline goes."""
        if self.faults is not None:
            values = self.faults.signals(name, values, self.t)
            if self.j1939 is not None:
                self.diagnosis.sent(name, values, self.t)
        msg = self.codec.encode(name, values, timestamp=self.t)
        msg.is_rx = False
        claimed = self.j1939 is not None and name in self._own
        if claimed and self.j1939.outgoing(msg, self.j1939_now()) is None:
            return  # from the claimed address, once settled
        if self.faults is not None:
            msg = self.faults.frame(name, msg, self.t)
            if msg is None:
                return
        self._transmit(name, msg, key, lateness, claimed)

    def _send_cyclic(self, name: str) -> None:
        sensors = self.engine.sensors()
        extra = self._extra(name, sensors)
        self._send(name, self.frames.cyclic(name, sensors, extra), lateness=self.stats.lateness_cyclic_s)

    def _extra(self, name: str, sensors: Any) -> dict[str, float]:
        if name == "EEC1":
            return {"imep_bar": sum(self._imep.values()) / len(self._cylinders)}
        if name == "IC1":
            return {"t_em_K": float(self.engine.air.out.T_em)}
        if name == "BENCH_CMD":
            return {
                "run_state": 2 if self._run_state == 2 else 1,
                "phase": self.scenario.phase_at(self.t),
                "ca50_ref": self._targets["ca50_ref"],
                "boost_bar": self._targets["boost_bar"],
                "egr": self._targets["egr"],
            }
        if name == "ENGINE_STATUS":
            mask = sum(1 << (c - 1) for c in self._cylinders if self._on_base_map(c))
            return {
                "cycle": self._cycle,
                "fallback_mask": mask,
                "rejected": self.intake.total_rejected,
                "missed": sum(self.stats.missed_commands.values()),
                "sim_mode": int(self.mode),
                "run_state": self._run_state,
            }
        return {}

    def _on_base_map(self, cylinder: int) -> bool:
        return self._misses_in_row[cylinder] >= self.ecu.cmd_timeout_cycles

    # -- crank events ----------------------------------------------------------------------------
    def _on_crank(self, event: crank.CrankEvent) -> None:
        if event.kind is crank.Kind.LATCH:
            self._latch(event.slot, event.cylinder, event.cycle)
        elif event.kind is crank.Kind.TDC:
            latched = self._latched[event.slot]
            latched.result = self.engine.combust(event.cylinder, latched.soi_cad, latched.fueled)
            self._last_applied[event.cylinder] = latched.soi_cad
            self._imep[event.cylinder] = latched.result.imep_bar
            if self.j1939 is not None and latched.fueled and latched.result.ca50_cad is None:
                self.diagnosis.misfires.add(event.cylinder)
            self._cycle = max(self._cycle, event.cycle)
            if event.cycle >= 2:
                self._run_state = 1
        else:
            self._report(event.slot, event.cylinder, event.cycle)

    def _base_soi(self) -> float:
        sensors = self.engine.sensors()
        return self.ecu.base_soi_at(sensors.speed_rpm, sensors.p_im_kpa / 100.0)

    def _latch(self, slot: int, cylinder: int, cycle: int) -> None:
        self._next_cycle[cylinder] = cycle  # commands for this cycle are still accepted until now
        if self.mode is SimMode.LOCKSTEP:
            self._flush()
            self._drain()
        if cycle == 1:
            latched = _Latched(self._base_soi(), SoiSource.UNFUELLED, fueled=False)
        elif self.ecu.soi_override_cad is not None:
            self.intake.take(cylinder, cycle)  # commands are ignored (and not kept) under the override
            latched = _Latched(self.ecu.clamp(self.ecu.soi_override_cad), SoiSource.OVERRIDE, fueled=True)
        elif cycle == 2:
            latched = _Latched(self._base_soi(), SoiSource.BASE_MAP_STARTUP, fueled=True)
        else:
            if self.mode is SimMode.LOCKSTEP and not self.intake.has(cylinder, cycle):
                if not self._on_base_map(cylinder):  # timed out already: do not stall for it again
                    self._wait_for_command(cylinder, cycle)
            command = self.intake.take(cylinder, cycle)
            if command is not None:
                soi = self.intake.apply_limits(command.soi_cad, self._last_applied.get(cylinder))
                self._misses_in_row[cylinder] = 0
                self._last_valid[cylinder] = soi
                latched = _Latched(soi, SoiSource.COMMANDED, fueled=True)
            else:
                self.stats.missed_commands[cylinder] += 1
                self._misses_in_row[cylinder] += 1
                if self._on_base_map(cylinder) or cylinder not in self._last_valid:
                    latched = _Latched(self._base_soi(), SoiSource.BASE_MAP_TIMEOUT, fueled=True)
                else:
                    latched = _Latched(self._last_valid[cylinder], SoiSource.HELD_LAST_VALID, fueled=True)
        self._latched[slot] = latched
        self._latched.pop(slot - 2 * len(self._cylinders), None)
        self._next_cycle[cylinder] = cycle + 1

    def _wait_for_command(self, cylinder: int, cycle: int) -> None:
        """Lockstep: wait for this injection's command. Once a full wait has run out, the controller
        counts as silent and later waits are short (:data:`SILENT_WAIT_S`) until a command is
        accepted again, so a dead controller costs one ``lockstep_wait_s``, not one per cylinder."""
        self._flush()
        start = self.clock()
        wait_s = (
            min(self.ecu.lockstep_wait_s, SILENT_WAIT_S)
            if self._controller_silent
            else self.ecu.lockstep_wait_s
        )
        self._receive_until(start + wait_s, lambda: self.intake.has(cylinder, cycle))
        self._controller_silent = not self.intake.has(cylinder, cycle)
        self.stats.lockstep_wait_s += self.clock() - start

    def _report(self, slot: int, cylinder: int, cycle: int) -> None:
        latched = self._latched[slot]
        assert latched.result is not None
        self._send(
            "COMBUSTION",
            self.frames.combustion(latched.result, cycle, latched.source),
            (cylinder, cycle),
            self.stats.lateness_combustion_s,
        )
        self._send("COMBUSTION_DETAIL", self.frames.detail(latched.result, cycle))
        for page in self.frames.truth_pages(latched.result):
            self._send("SIM_TRUTH", page)

    # -- frames in -------------------------------------------------------------------------------
    def _on_frame(self, msg: can.Message) -> None:
        wall = self.clock()
        name = (
            self.codec.name_of(msg.arbitration_id) if msg.is_extended_id and not msg.is_error_frame else None
        )
        if name is None:
            if self._foreign_this_tick >= FOREIGN_LOG_PER_TICK:
                self.stats.frames_shed += 1  # a flood: this tick's share of foreign traffic is used up
                return
            self._foreign_this_tick += 1
            self.stats.foreign_frames += 1
        msg.timestamp = self.t
        msg.is_rx = True
        if self.listener is not None:
            self.listener.on_message_received(msg)
        if self.j1939 is not None and self.j1939.on_frame(msg):
            self._j1939_due = -math.inf  # a request or a claim may want an answer
            return  # a J1939 service frame, or a frame addressed to another node
        if name is None:
            return
        if self.faults is not None:  # faults on frames the engine receives (e.g. SOI_CMD lost)
            msg = self.faults.frame(name, msg, self.t)
            if msg is None:
                return
        self._receive(name, msg, wall)

    def _receive(self, name: str, msg: can.Message, wall: float) -> None:
        self.stats.received[name] += 1
        if name == "SOI_CMD" and self.j1939 is not None:
            self.intake.controller_address = self.j1939.peer_address()  # the claimed controller's
        if name == "SOI_CMD" and self.intake.offer(msg, self._next_cycle) is None:
            self._controller_silent = False
            command = self.intake.last_accepted
            assert command is not None
            sent = self._report_sent_wall.pop((command.cylinder, command.cycle - 1), None)
            if sent is not None:
                self.stats.loop_latency_s.append(wall - sent)
                self._command_poll_until = 0.0  # what the last COMBUSTION frame asked for came
