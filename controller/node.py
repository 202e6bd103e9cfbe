"""The controller CAN node: reads what a production engine (plus a combustion analyser) sends,
runs the selected law per cylinder, and sends one SOI_CMD (and CTRL_STATUS) per cylinder per cycle.

Inputs, and only these: EEC1, AIRPATH (or IC1 + AT1IG1 + EGF1 + LFE1 when AIRPATH is stale),
COMBUSTION and BENCH_CMD; EI (SPN 1209 exhaust pressure) with IC1 (SPN 106, SPN 173 exhaust
temperature) for the hybrid law's residual estimate, when they are fresh. SIM_TRUTH is never
decoded (it is counted and dropped unread).

Timing is crank-synchronous: every valid COMBUSTION frame (cylinder ``c``, cycle ``k``) moves the
controller's notion of engine position to that firing slot; each cylinder whose latest firing slot
is at or before it and whose next cycle has no command yet gets one, addressed to that next cycle.
Normally that is cylinder ``c`` for cycle ``k+1``; if ``c``'s own frame was lost, the next frame
of another cylinder triggers it (with feedforward, since its CA50 is missing). Commands start with
cycle 3 (cycle 1 is unfuelled and cycle 2 runs the engine's base map, as in the paper).

An engine restart (a new engine process, or the engine's ECU rebooted) is noticed by its cycle
counter going back: a COMBUSTION frame at least a cycle behind the engine position, confirmed by the
next frame one slot or a few after it, or a single such frame after no COMBUSTION frame at all
came for :data:`ENGINE_SILENT_S` (then the E2E history of the old run is forgotten first, so that
the new run's first frame is not rejected as a counter jump; a stream that keeps coming with a
stuck counter is not silent and stays rejected). The controller then starts over as for a new
engine: position, laws, E2E state and the firing-order check; cycle 3 is commanded again. With J1939
services the restart is seen earlier still: an engine ECU claims its address as it starts (J1939-81),
so a claim of the engine's NAME that no Request for Address Claimed asked for starts the controller
over before the new run's first COMBUSTION frame.

Ages are measured in engine time (firing slots times the slot duration at the measured speed), so
realtime and lockstep runs behave the same. Equivalence ratio: the AIRPATH signal; when AIRPATH
is stale, phi = (A/F)_s * fuel mass flow (LFE1) / fresh air flow (EGF1), and intake O2 follows
from the EGR fraction W_egr / (W_egr + W_air) (EGF1) and the exhaust O2 (AT1IG1).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import can

from common.stats import percentiles_ms
from dbc import Codec, CodecError, E2EReceiver
from dbc.codec import unwrap_counter
from j1939 import DtcTable
from j1939.config import J1939Config

from .firing import FiringOrderCheck, mismatch_text
from .laws import Ca50Feedback, Measurements
from .model import X_O2_AMB, ControlModel
from .modes import Fault
from .netservices import ControllerServices
from .pacing import Pacing
from .supervisor import Ca50Input, ControllerConfig, CylinderCommand, CylinderController, LawName

AFR_STOICH = 14.57  #: stoichiometric air/fuel mass ratio of diesel
DIESEL_DENSITY_KG_L = 0.832
_O2_VOLUME_TO_MASS = 32.0 / 28.9
INPUTS = frozenset({"EEC1", "AIRPATH", "IC1", "AT1IG1", "EGF1", "LFE1", "EI", "COMBUSTION", "BENCH_CMD"})
FIRST_COMMANDED_CYCLE = 3
ENGINE_SILENT_S = 1.0
RESYNC_SLOTS = 6 * 50  #: a COMBUSTION frame further ahead than this must be confirmed by the next one


log = logging.getLogger("controller")


@dataclass
class _Latest:
    signals: dict[str, float]
    slot: int


@dataclass
class ControllerStats:
    received: Counter[str] = field(default_factory=Counter)
    ignored: Counter[str] = field(default_factory=Counter)
    e2e_rejected: Counter[str] = field(default_factory=Counter)
    commands: Counter[str] = field(default_factory=Counter)
    faults: Counter[str] = field(default_factory=Counter)
    processing_s: list[float] = field(default_factory=list)
    engine_silent_events: int = 0
    engine_restarts: int = 0
    send_failures: int = 0
    reference_stale_commands: int = 0
    held_before_claim: int = 0


class ControllerNode(ControllerServices, Pacing):
    """Crank-synchronous controller on a bus (see module docstring).

    :param bus: any object with python-can's ``send``/``recv`` (e.g. :class:`transport.ResilientBus`).
    :param listener: optional log writer that sees every frame received and sent.
    :param busy_poll: :meth:`run` polls the bus without sleeping around each expected COMBUSTION
        frame (:mod:`controller.pacing`).
    """

    def __init__(
        self,
        bus: Any,
        codec: Codec,
        model: ControlModel,
        config: ControllerConfig,
        law: LawName,
        *,
        listener: can.Listener | None = None,
        stop: threading.Event | None = None,
        clock: Callable[[], float] = time.perf_counter,
        j1939: J1939Config | None = None,
        dtc_table: DtcTable | None = None,
        busy_poll: bool = False,
    ) -> None:
        self.bus = bus
        self.busy_poll = busy_poll
        self.codec = codec
        self.config = config
        self.law = law
        self.listener = listener
        self.stop = stop or threading.Event()
        self.clock = clock
        self.firing_order = config.firing_order
        self._n = len(self.firing_order)
        self._position = {c: i for i, c in enumerate(self.firing_order)}
        self.model = model
        self.stats = ControllerStats()
        self._cycle_modulo = codec.modulo("COMBUSTION", "Cycle")
        self._latest: dict[str, _Latest] = {}
        self._ref: float | None = None
        self._ref_slot = -1
        self._last_combustion_wall: float | None = None  #: the last valid COMBUSTION frame (clock s)
        self._last_combustion_rx: float | None = None  #: the last COMBUSTION frame, valid or not
        self._combustion_gap_s: float | None = None  #: between the last two COMBUSTION frames (< 1 s)
        self._after_silence = False  #: no COMBUSTION frame for ENGINE_SILENT_S before the next valid one
        self._silent = False
        self.last_commands: dict[int, CylinderCommand] = {}
        self._init_j1939(j1939, dtc_table, clock)
        self._start_engine()

    def _start_engine(self) -> None:
        """The state that belongs to one run of the engine: set at start and after a restart."""
        self.firing_check = FiringOrderCheck(self.firing_order)
        self.cylinders = {c: CylinderController(c, self.model, self.config) for c in self.firing_order}
        self._e2e = E2EReceiver()
        self._slot = -1
        self._feedback: dict[int, Ca50Feedback] = {}
        self._e2e_bad: dict[int, bool] = {c: False for c in self.firing_order}
        self._bad_since_valid = 0  #: COMBUSTION frames rejected since the last valid one
        self._resync_slot: int | None = None  #: an unconfirmed far jump ahead of the engine position
        self._restart_slot: int | None = None  #: an unconfirmed jump back (a restarted engine?)
        self._commanded_cycle: dict[int, int] = {c: FIRST_COMMANDED_CYCLE - 1 for c in self.firing_order}

    def _engine_restarted(self, keep_e2e: bool, sign: str = "cycle counter went back") -> None:
        """Start over for a restarted engine; what was received from it lately keeps its age."""
        e2e, old_slot = self._e2e, self._slot
        self._start_engine()
        if keep_e2e:  # the new run's streams are in sync already (its frames passed the check)
            self._e2e = e2e
        for entry in self._latest.values():
            entry.slot -= old_slot + 1  # relative to the new run's position (-1 before its first frame)
        self._ref_slot -= old_slot + 1
        self.stats.engine_restarts += 1
        log.warning("controller: engine restart detected (%s); starting over", sign)

    # -- loop ------------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Serve until :attr:`stop` is set; returns the summary."""
        start = self.clock()
        while not self.stop.is_set():
            self.poll(self._wait_s())
        return self.summary(self.clock() - start)

    def poll(self, timeout_s: float = 0.0) -> bool:
        """One step of the loop: receive at most one frame (waiting up to ``timeout_s`` seconds; 0
        does not wait), check the engine watchdog, handle the frame. Returns whether a frame came.
        A driver that owns the bus (the bench's in-process runner) calls it until it returns False."""
        msg = self.bus.recv(timeout_s)
        self._watchdog()  # also while other frames keep coming: a dead analyser is noticed
        if msg is not None:
            self.on_frame(msg)
        self._poll_services()
        return msg is not None

    def _watchdog(self) -> None:
        last = self._last_combustion_wall
        if last is not None and not self._silent and self.clock() - last > ENGINE_SILENT_S:
            self._silent = True
            self.stats.engine_silent_events += 1

    # -- frames in -------------------------------------------------------------------------------
    def on_frame(self, msg: can.Message) -> None:
        """Handle one received frame (public for replay tests)."""
        t0 = self.clock()
        if self.listener is not None:
            self.listener.on_message_received(msg)
        if self.j1939 is not None and self.j1939.on_frame(msg, self.j1939_clock()):
            self._j1939_due = -math.inf  # a request or a claim may want an answer
            if self.engine_address() in self.j1939.restarted_peers():
                self._engine_restarted(keep_e2e=False, sign="it claimed its address again, unasked")
            return  # a J1939 service frame, or a frame addressed to another node
        name = (
            self.codec.name_of(msg.arbitration_id) if msg.is_extended_id and not msg.is_error_frame else None
        )
        if name is None or name not in INPUTS:
            self.stats.ignored[name or "foreign"] += 1
            return
        from_engine = self.j1939 is None or msg.arbitration_id & 0xFF == self.engine_address()
        if name != "BENCH_CMD" and not from_engine:
            self.stats.ignored[f"{name}.source_address"] += 1  # not from the engine that claimed
            return
        spec = self.codec.spec(name)
        if name == "COMBUSTION":
            last, self._last_combustion_rx = self._last_combustion_rx, t0
            gap_s = None if last is None else t0 - last
            self._combustion_gap_s = gap_s if gap_s is not None and 0 < gap_s < ENGINE_SILENT_S else None
            if gap_s is not None and gap_s > ENGINE_SILENT_S:  # no COMBUSTION frame at all for so long
                self._e2e.reset()  # a restarted engine's counters start anew: its first frames must pass
                self._after_silence = True
        if spec.is_protected:
            reason = self._e2e.check(msg.arbitration_id, bytes(msg.data), spec.e2e_data_id)  # type: ignore[arg-type]
            if reason is not None:
                self.stats.e2e_rejected[f"{name}.{reason}"] += 1
                if name == "COMBUSTION":
                    self._e2e_bad[self._expected_next_cylinder()] = True
                    self._bad_since_valid += 1
                return
        try:
            signals = self.codec.decode(msg).signals
        except CodecError:
            self.stats.ignored[f"{name}.decode"] += 1
            return
        self.stats.received[name] += 1
        if name == "COMBUSTION":
            self._on_combustion(signals)
            self.stats.processing_s.append(self.clock() - t0)
        elif name == "BENCH_CMD":
            self._ref = float(signals["CA50Ref"])
            self._ref_slot = self._slot
        else:
            self._latest[name] = _Latest(signals, self._slot)

    def _expected_next_cylinder(self) -> int:
        """The cylinder a rejected COMBUSTION frame most likely belonged to: the next firing slot
        after the last valid frame and the frames rejected since."""
        position = (self._slot + 1 + self._bad_since_valid) % self._n if self._slot >= 0 else 0
        return self.firing_order[position]

    def _on_combustion(self, signals: dict[str, float]) -> None:
        cylinder = int(signals["Cylinder"])
        if cylinder not in self._position:
            self.stats.ignored["COMBUSTION.cylinder"] += 1
            return
        was_silent, self._after_silence = self._after_silence, False
        self._last_combustion_wall = self.clock()
        self._silent = False
        cycle = self._unwrap(int(signals["Cycle"]), cylinder)
        slot = self.firing_check.slot(cylinder, cycle)
        if slot <= self._slot - self._n:
            # A cycle or more behind: a replayed or delayed frame, or a restarted engine. A restart
            # is confirmed by a silence before it or by the next frame following on from it.
            pending, self._restart_slot = self._restart_slot, slot
            if not (was_silent or (pending is not None and 0 < slot - pending <= self._n)):
                self.stats.ignored["COMBUSTION.old"] += 1
                return
            self._engine_restarted(keep_e2e=True)
            cycle = self._unwrap(int(signals["Cycle"]), cylinder)
            slot = self.firing_check.slot(cylinder, cycle)
        self._restart_slot = None
        if self.firing_check.observe(cylinder, cycle):
            observed = self.firing_check.observed_order()
            log.error("controller: fault FIRING_ORDER: %s", mismatch_text(self.firing_order, observed))
        if self._slot >= 0 and slot > self._slot + RESYNC_SLOTS:
            # Far ahead: a long outage, or a forged frame that passed CRC and counter by chance
            # (1 in ~1400 random payloads); one such frame must not move the engine position
            # away for good. Accept the jump once the next frame confirms it.
            pending, self._resync_slot = self._resync_slot, slot
            if pending is None or not 0 < slot - pending <= self._n:
                self.stats.ignored["COMBUSTION.ahead"] += 1
                return
        self._resync_slot = None
        self._slot = max(self._slot, slot)
        self._bad_since_valid = 0
        self._e2e_bad[cylinder] = False
        if int(signals["CA50Valid"]) == 1:
            self._feedback[cylinder] = Ca50Feedback(float(signals["CA50"]), float(signals["SOI"]), cycle)
        for other in self.firing_order:
            latest_cycle = self._latest_cycle(other)
            target = latest_cycle + 1
            if target >= FIRST_COMMANDED_CYCLE and self._commanded_cycle[other] < target:
                self._command(other, target)

    def _latest_cycle(self, cylinder: int) -> int:
        """Engine cycle of ``cylinder``'s most recent firing slot at or before the current slot."""
        cycle = self._slot // self._n + 1
        return cycle if self._position[cylinder] <= self._slot % self._n else cycle - 1

    def _unwrap(self, field_value: int, cylinder: int) -> int:
        if self._slot < 0:
            return field_value if field_value > 0 else self._cycle_modulo
        return unwrap_counter(field_value, self._slot // self._n + 1, self._cycle_modulo)

    # -- control ---------------------------------------------------------------------------------
    def _slot_s(self, speed_rpm: float) -> float:
        """One firing slot in seconds: 720 CAD over the firing order's cylinders at ``speed_rpm`` rpm."""
        return 120.0 / (self._n * speed_rpm)

    def measurements(self) -> tuple[Measurements | None, float]:
        """Latest measurements and their age in seconds of engine time (``inf`` when missing)."""
        eec1 = self._latest.get("EEC1")
        if eec1 is None:
            return None, math.inf
        speed = float(eec1.signals["EngineSpeed"])
        if speed <= 0:
            return None, math.inf
        slot_s = self._slot_s(speed)
        air = self._latest.get("AIRPATH")
        timeout = self.config.sensor_timeout_s
        if air is not None and (self._slot - air.slot) * slot_s <= timeout:
            s = air.signals
            meas = Measurements(
                speed_rpm=speed,
                p_im_bar=float(s["IntakeManifoldPressure"]) / 100.0,
                t_im_K=float(s["IntakeManifoldTemp"]),
                x_o2_amb=X_O2_AMB,
                x_o2_int=float(s["IntakeO2Fraction"]),
                x_o2_exh=float(s["ExhaustO2Fraction"]),
                phi=float(s["EquivalenceRatio"]),
            )
            used = {"EEC1": eec1, "AIRPATH": air}
        else:
            parts = [self._latest.get(n) for n in ("IC1", "AT1IG1", "EGF1", "LFE1")]
            if any(p is None for p in parts):
                return None, math.inf
            ic1, at1, egf1, lfe1 = parts  # type: ignore[misc]
            w_air = float(egf1.signals["EngIntakeAirMassFlowRate"])
            w_egr = float(egf1.signals["EngEGR1MassFlowRate"])
            fuel_kg_h = float(lfe1.signals["EngFuelRate"]) * DIESEL_DENSITY_KG_L
            if w_air <= 0:
                return None, math.inf
            x_exh = float(at1.signals["Aftrtrtmnt1IntakePercentOxygen"]) / 100.0 * _O2_VOLUME_TO_MASS
            egr = w_egr / (w_egr + w_air)
            meas = Measurements(
                speed_rpm=speed,
                p_im_bar=(
                    float(ic1.signals["EngIntakeManifold1Press"]) + float(ic1.signals["EngAirInletPress"])
                )
                / 100.0,
                t_im_K=float(ic1.signals["EngIntakeManifold1Temp"]) + 273.15,
                x_o2_amb=X_O2_AMB,
                x_o2_int=X_O2_AMB - egr * (X_O2_AMB - x_exh),
                x_o2_exh=x_exh,
                phi=AFR_STOICH * fuel_kg_h / w_air,
            )
            used = {"EEC1": eec1, "IC1": ic1, "AT1IG1": at1, "EGF1": egf1, "LFE1": lfe1}
        return self._with_exhaust(meas, slot_s), self._age_s(used, slot_s)

    def _with_exhaust(self, meas: Measurements, slot_s: float) -> Measurements:
        """``meas`` with the exhaust manifold pressure (EI SPN 1209 gauge + IC1 SPN 106) and temperature
        (IC1 SPN 173) when both frames are fresh (each within its own allowance, as in :meth:`_age_s`);
        they are optional inputs and never make the measurements stale."""
        ei, ic1 = self._latest.get("EI"), self._latest.get("IC1")
        timeout = self.config.sensor_timeout_s
        if ei is None or ic1 is None or self._age_s({"EI": ei, "IC1": ic1}, slot_s) > timeout:
            return meas
        p_em_kpa = float(ei.signals["EngExhaustGasPress"]) + float(ic1.signals["EngAirInletPress"])
        return dataclasses.replace(
            meas, p_em_bar=p_em_kpa / 100.0, t_em_K=float(ic1.signals["EngExhaustGasTemp"]) + 273.15
        )

    def _age_s(self, used: dict[str, _Latest], slot_s: float) -> float:
        """Age of the oldest input in engine time, each input judged against its own period: a
        message slower than the timeout (IC1 every 500 ms) may be up to 1.5 periods old; the result
        is scaled so that ``sensor_timeout_s`` stays the supervisor's one threshold."""
        timeout = self.config.sensor_timeout_s
        worst = 0.0
        for name, entry in used.items():
            allowance = max(timeout, 1.5 * (self.codec.spec(name).cycle_time_s or 0.0))
            worst = max(worst, max(0, self._slot - entry.slot) * slot_s / allowance)
        return worst * timeout

    def _ca50_input(self, cylinder: int) -> Ca50Input:
        """The latest CA50 sample of a cylinder; how old it may be is the supervisor's
        ``ca50_timeout_cycles`` (a repeated sample is counted as "no new sample")."""
        feedback = self._feedback.get(cylinder)
        return Ca50Input(feedback=feedback, fresh=feedback is not None, e2e_ok=not self._e2e_bad[cylinder])

    def _command(self, cylinder: int, cycle: int) -> None:
        meas, age_s = self.measurements()
        controller = self.cylinders[cylinder]
        ref = self._reference()
        command = controller.step(
            self.law,
            meas,
            sensors_age_s=age_s,
            ca50=self._ca50_input(cylinder),
            ca50_ref_cad=ref,
        )
        if self.firing_check.mismatch:
            command = dataclasses.replace(command, faults=command.faults | Fault.FIRING_ORDER)
        self._commanded_cycle[cylinder] = cycle
        self._send(  # first: the engine waits for it; the bookkeeping below does not
            "SOI_CMD",
            {
                "Cylinder": cylinder,
                "Cycle": cycle % self._cycle_modulo,
                "SOI": command.soi_cad,
                "Mode": int(command.mode),
            },
        )
        if self.j1939 is not None:
            self._diagnose(cylinder, command.faults)
        self.last_commands[cylinder] = command
        self.stats.commands[command.mode.name] += 1
        for bit in type(command.faults):
            if bit and bit in command.faults:
                self.stats.faults[bit.name or str(int(bit))] += 1
        self._send(
            "CTRL_STATUS",
            self.codec.saturate(
                "CTRL_STATUS",
                {
                    "Cylinder": cylinder,
                    "Mode": int(command.mode),
                    "X1Hat": command.x1_hat if command.x1_hat is not None else 0.0,
                    "X2Hat": command.x2_hat if command.x2_hat is not None else 0.0,
                    "Faults": int(command.faults) & 0xFF,
                    "Counter": self.stats.commands.total() % 16,
                },
            ),
        )

    def _reference(self) -> float | None:
        """The bench's CA50 reference, or ``None`` (the configured default) when no BENCH_CMD was
        received within ``sensor_timeout_s`` of engine time (the bench stopped requesting)."""
        if self._ref is None:
            return None
        eec1 = self._latest.get("EEC1")
        speed = float(eec1.signals["EngineSpeed"]) if eec1 is not None else 0.0
        if speed > 0 and (self._slot - self._ref_slot) * self._slot_s(speed) > self.config.sensor_timeout_s:
            self.stats.reference_stale_commands += 1
            return None
        return self._ref

    def _send(self, name: str, values: dict[str, float]) -> None:
        msg = self.codec.encode(name, values, source_address=self.config.source_address)
        if self.j1939 is not None and not self._addressed(name, msg):
            return
        self._put(msg)

    def _put(self, msg: can.Message) -> None:
        ok = self.bus.send(msg)
        if ok is False:
            self.stats.send_failures += 1
        if self.listener is not None:
            msg.timestamp = time.time()
            self.listener.on_message_received(msg)

    # -- summary ---------------------------------------------------------------------------------
    def summary(self, wall_s: float) -> dict[str, Any]:
        stats = self.stats
        return {
            "law": str(self.law),
            "wall_time_s": round(wall_s, 3),
            "busy_poll": self.busy_poll,
            "frames_received": dict(sorted(stats.received.items())),
            "frames_ignored": dict(sorted((stats.ignored + self._to_others()).items())),
            "e2e_rejected": dict(sorted(stats.e2e_rejected.items())),
            "commands_by_mode": dict(sorted(stats.commands.items())),
            "fault_bits_raised": dict(sorted(stats.faults.items())),
            "processing_ms": percentiles_ms(stats.processing_s),
            "engine_silent_events": stats.engine_silent_events,
            "engine_restarts": stats.engine_restarts,
            "engine_silent_now": self._silent,
            "send_failures": stats.send_failures,
            "reference_stale_commands": stats.reference_stale_commands,
            "held_before_claim": stats.held_before_claim,
            "j1939": self.j1939.summary() if self.j1939 is not None else None,
            "firing_order": {
                "configured": list(self.firing_order),
                "mismatch": self.firing_check.mismatch,
                "observed": list(self.firing_check.observed_order() or ()) or None,
            },
        }
