"""``hil soak``: a realtime session of both nodes on the embedded hub with periodic faults, and what
each fault cost, from the nodes' own logs and summaries and a passive monitor on the bus.

Every ``period_s`` wall seconds one fault, in turn:

- ``hub_restart``: the hub process is killed (SIGKILL) and started again on the same port after
  :data:`HUB_DOWN_S`; both nodes must notice the lost connection and reconnect;
- ``engine_restart``: the engine process is stopped (SIGTERM, as an ECU reboot: its log and summary
  are kept) and a new one started at once, from cycle 1;
- ``controller_restart``: the controller is killed (SIGKILL, no goodbye) and a new one started;
- ``flood``: for :data:`FLOOD_S` a third client sends as fast as it can random frames (random 11- and
  29-bit ids, lengths and payloads) and random payloads on our own ids (COMBUSTION, SOI_CMD,
  BENCH_CMD): the fuzz frames.

Figures (``soak.json`` and a table): frames lost (COMBUSTION frames the engine's transport took
that the monitor never saw), commands missed (engine latches without a valid command, by the fault
that preceded them), recovery cycles per fault (engine cycles from the fault's end until every
cylinder runs a commanded SOI again; for an engine restart counted from cycle 3, the first one a
controller can command), fuzz frames tried, crashes (a node or the hub exiting on its own), and
applied SOI outside the engine file's safe window (unsafe SOI applied).
"""

from __future__ import annotations

import json
import random
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import can

from dbc import Codec
from emulator.config import load_engine_file
from emulator.frames import COMMANDED
from transport import ResilientBus, hub_config, open_bus

from .buslog import decode_frames, read_log
from .nodes import NodeProcess
from .run import bus_args

FAULT_KINDS = ("hub_restart", "engine_restart", "controller_restart", "flood")
HUB_DOWN_S = 1.0  #: wall seconds the hub stays down in a hub restart
FLOOD_S = 3.0  #: wall seconds of a flood
FIRST_COMMANDED_CYCLE = 3  #: cycle 1 is unfuelled, cycle 2 the engine's base map
OWN_IDS = ("COMBUSTION", "SOI_CMD", "BENCH_CMD")  #: whose ids the flood forges (random payloads)
SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "case2.yaml"


#: The hub module run as a script: it needs only the standard library, so it starts in tens of ms.
_HUB_SCRIPT = str(Path(__file__).resolve().parents[1] / "transport" / "hub.py")


class HubProcess:
    """``can-hub`` (:func:`transport.hub.main`) in its own process, killed and restarted on the same port."""

    def __init__(self, port: int = 0) -> None:
        self.port = port
        self.proc: subprocess.Popen[str] | None = None
        self.start()

    def start(self) -> None:
        deadline = time.monotonic() + 10
        while True:
            proc = subprocess.Popen([sys.executable, _HUB_SCRIPT, "--port", str(self.port)],
                                    stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)  # fmt: skip
            assert proc.stderr is not None
            match = re.search(r"127\.0\.0\.1:(\d+);", proc.stderr.readline())
            if match:
                self.port, self.proc = int(match.group(1)), proc
                threading.Thread(target=proc.stderr.read, daemon=True).start()  # never blocks it
                return
            proc.kill()
            proc.wait(5)
            if time.monotonic() > deadline:  # the port stayed taken
                raise RuntimeError(f"hub: cannot start on port {self.port}")
            time.sleep(0.1)

    def kill(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait(10)

    def crashed(self) -> bool:
        """It exited although nobody killed it."""
        return self.proc is not None and self.proc.poll() is not None

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    @property
    def config(self) -> dict[str, Any]:
        return hub_config(self.port)


class Monitor(threading.Thread):
    """A passive client: the wall time and (cylinder, cycle) of every COMBUSTION frame on the bus."""

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__(daemon=True, name="soak-monitor")
        self.codec = Codec()
        self.bus = ResilientBus(config, retry_s=0.05, max_retry_s=0.2)
        self.seen: list[tuple[float, int, int]] = []
        self.halt = threading.Event()

    def run(self) -> None:
        group = self.codec.spec("COMBUSTION").frame_id & 0x03FFFF00
        while not self.halt.is_set():
            msg = self.bus.recv(0.1)
            if msg is not None and msg.is_extended_id and msg.arbitration_id & 0x03FFFF00 == group:
                if len(msg.data) == 8:
                    s = self.codec.decode(msg).signals
                    self.seen.append((time.time(), int(s["Cylinder"]), int(s["Cycle"])))
        self.bus.shutdown()


def flood(config: dict[str, Any], seconds: float, rng: random.Random) -> int:
    """Random frames and random payloads on our own ids, as fast as the hub takes them; frames sent."""
    codec = Codec.default()
    own = [codec.spec(name).frame_id for name in OWN_IDS]
    sent = 0
    with open_bus(config) as bus:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if rng.random() < 0.1:
                can_id, extended = rng.choice(own), True
            else:
                extended = rng.random() < 0.5
                can_id = rng.getrandbits(29 if extended else 11)
            data = rng.randbytes(rng.randint(0, 8))
            bus.send(can.Message(arbitration_id=can_id, is_extended_id=extended, data=data))
            sent += 1
    return sent


@dataclass
class EngineRun:
    """One engine process of the session."""

    node: NodeProcess
    log: Path
    summary: Path
    ready_wall: float = 0.0  #: wall time of its ``ready`` event
    end_wall: float = 0.0
    stopped_by_us: bool = False
    progress: list[tuple[float, float]] = field(default_factory=list)  #: (wall s, simulated s) reported

    def sim_time(self, wall: float) -> float:
        """Simulated time at a wall time, from the last progress report before it (realtime, scale 1)."""
        return sim_time(self.progress, wall, self.ready_wall)


def sim_time(progress: list[tuple[float, float]], wall: float, ready_wall: float) -> float:
    """Simulated s at ``wall`` from (wall s, simulated s) progress reports (the last one before it)."""
    before = [(w, t) for w, t in progress if w <= wall]
    w0, t0 = before[-1] if before else (progress[0] if progress else (ready_wall, 0.0))
    return t0 + (wall - w0)


@dataclass
class Fault:
    kind: str
    start_wall: float
    end_wall: float = 0.0
    detail: dict[str, Any] = field(default_factory=dict)


class Soak:
    """The session (see the module docstring); :meth:`run` returns the report."""

    def __init__(self, minutes: float, out: Path, *, period_s: float = 15.0, law: str = "adaptive",
                 seed: int = 0, progress: TextIO | None = None) -> None:  # fmt: skip
        self.duration_s = 60.0 * minutes
        self.out = out
        self.period_s = period_s
        self.law = law
        self.rng = random.Random(seed)
        self.progress = progress
        self.engines: list[EngineRun] = []
        self.controllers: list[NodeProcess] = []
        self.faults: list[Fault] = []
        self.crashes: list[str] = []
        self.fuzz_frames = 0

    def _say(self, text: str) -> None:
        if self.progress is not None:
            self.progress.write(f"hil soak: {text}\n")
            self.progress.flush()

    def _start_controller(self) -> None:
        i = len(self.controllers)
        args = ["--law", self.law, "--log", str(self.out / f"controller-{i}.blf"),
                "--summary", str(self.out / f"controller-{i}.json"), *bus_args(self.hub.config)]  # fmt: skip
        node = NodeProcess("controller", args)
        node.wait_for("ready")
        self.controllers.append(node)

    def _start_engine(self, remaining_s: float) -> None:
        i = len(self.engines)
        log, summary = self.out / f"engine-{i}.blf", self.out / f"engine-{i}.json"
        args = ["--scenario", str(SCENARIO), "--mode", "realtime", "--duration", f"{remaining_s:.3f}",
                "--log", str(log), "--summary", str(summary), *bus_args(self.hub.config)]  # fmt: skip
        reports: list[tuple[float, float]] = []
        node = NodeProcess("emulator", args, on_progress=lambda t_s, _: reports.append((time.time(), t_s)))
        run = EngineRun(node, log, summary, progress=reports)
        run.node.wait_for("ready")
        run.ready_wall = time.time()
        self.engines.append(run)

    def _check_crashes(self) -> None:
        """A node or the hub that exited on its own is a crash: counted, and started again."""
        controller, engine = self.controllers[-1], self.engines[-1]
        if not controller.alive():
            self.crashes.append(f"controller exited {controller.proc.returncode}")
            self._start_controller()
        finished = engine.node.proc.returncode == 0 and "done" in engine.node.events
        if not engine.node.alive() and not finished:
            self.crashes.append(f"emulator exited {engine.node.proc.returncode}")
            engine.end_wall = time.time()
            self._start_engine(max(5.0, self.duration_s - (time.monotonic() - self._t0)))
        if self.hub.crashed():
            self.crashes.append(f"hub exited {self.hub.proc.returncode if self.hub.proc else ''}")
            self.hub.start()

    def _inject(self, kind: str, t0: float) -> Fault:
        fault = Fault(kind, time.time())
        if kind == "hub_restart":
            self.hub.kill()
            time.sleep(HUB_DOWN_S)
            self.hub.start()
        elif kind == "engine_restart":
            old = self.engines[-1]
            old.stopped_by_us = True
            old.node.stop()
            old.end_wall = time.time()
            self._start_engine(max(5.0, self.duration_s - (time.monotonic() - t0)))
        elif kind == "controller_restart":
            self.controllers[-1].proc.kill()
            self.controllers[-1].proc.wait(10)
            self._start_controller()
        else:
            n = flood(self.hub.config, FLOOD_S, self.rng)
            self.fuzz_frames += n
            fault.detail["frames"] = n
        fault.end_wall = time.time()
        self.faults.append(fault)
        return fault

    def run(self) -> dict[str, Any]:
        self.out.mkdir(parents=True, exist_ok=True)
        self.hub = HubProcess()
        monitor = Monitor(self.hub.config)
        monitor.start()
        t0 = self._t0 = time.monotonic()
        try:
            self._start_controller()
            self._start_engine(self.duration_s)
            n = 0
            while time.monotonic() - t0 < self.duration_s - self.period_s:
                next_at = t0 + (n + 1) * self.period_s
                while time.monotonic() < next_at:
                    time.sleep(0.2)
                    self._check_crashes()
                kind = FAULT_KINDS[n % len(FAULT_KINDS)]
                self._say(f"{time.monotonic() - t0:6.1f} s: {kind}")
                self._inject(kind, t0)
                n += 1
            engine = self.engines[-1]
            engine.node.wait_for("done", timeout_s=self.duration_s + 60, watch=self._check_crashes)
            engine.end_wall = time.time()
        finally:
            for run in self.engines:
                run.node.stop()
            for node in self.controllers:
                node.stop()
            monitor.halt.set()
            monitor.join(5)
            self.hub.stop()
        report = analyse(self, monitor.seen)
        (self.out / "soak.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        return report


def _combustion_tx(path: Path) -> list[tuple[float, int, int, int, float]]:
    """(simulated s, cylinder, cycle, SoiSource, SOI) of the COMBUSTION frames an engine sent."""
    frames = (m for m in read_log(path) if not m.is_rx)
    decoded = decode_frames(frames, names={"COMBUSTION"}, e2e=False)
    return [(d.timestamp, int(d.signals["Cylinder"]), int(d.signals["Cycle"]), int(d.signals["SoiSource"]),
             float(d.signals["SOI"])) for d in decoded]  # fmt: skip


def recovery_cycles(rows: list[tuple[float, int, int, int, float]], from_cycle: int) -> int | None:
    """Engine cycles from ``from_cycle`` until every cylinder's applied SOI is commanded again and
    stays so for a cycle (``None``: never within the run)."""
    cylinders = {c for _, c, _, _, _ in rows}
    by_cycle: dict[int, dict[int, int]] = {}
    for _, cylinder, cycle, source, _ in rows:
        if cycle >= from_cycle:
            by_cycle.setdefault(cycle, {})[cylinder] = source
    for cycle in sorted(by_cycle):
        here = by_cycle[cycle]
        if set(here) == cylinders and set(here.values()) == {COMMANDED}:
            return cycle - from_cycle
    return None


def _cycle_at(rows: list[tuple[float, int, int, int, float]], t_sim: float) -> int | None:
    """The engine cycle at simulated time ``t_sim``, interpolated between the COMBUSTION frames
    logged before and after it (a gap in the log, e.g. while the hub was down, is bridged)."""
    if not rows:
        return None
    before = [(t, cycle) for t, _, cycle, _, _ in rows if t <= t_sim]
    after = [(t, cycle) for t, _, cycle, _, _ in rows if t > t_sim]
    if not before or not after:
        return (before[-1] if before else after[0])[1]
    (t1, k1), (t2, k2) = before[-1], after[0]
    return int(k1 + (k2 - k1) * (t_sim - t1) / (t2 - t1))


def analyse(soak: Soak, seen: list[tuple[float, int, int]]) -> dict[str, Any]:
    _, ecu = load_engine_file()
    lo, hi = ecu.soi_window_cad
    runs = [(run, _combustion_tx(run.log)) for run in soak.engines]
    lost = sent = applied = unsafe = 0
    missed_by_kind: dict[str, int] = {}
    for run, rows in runs:
        logged_missed = sum(1 for _, _, k, src, _ in rows if k >= FIRST_COMMANDED_CYCLE and src != COMMANDED)
        if run.summary.exists():  # latches while the bus was down: missed, but no frame of them was logged
            total = sum(json.loads(run.summary.read_text(encoding="utf-8"))["missed_commands"].values())
            if total > logged_missed:
                missed_by_kind["hub_restart"] = missed_by_kind.get("hub_restart", 0) + total - logged_missed
        end = run.end_wall or time.time()
        window = {(c, k) for w, c, k in seen if run.ready_wall - 1 <= w <= end + 1}
        mine = {(c, k) for _, c, k, _, _ in rows}
        sent += len(mine)
        lost += len(mine - window)
        for t, _, cycle, source, soi in rows:
            applied += 1
            unsafe += not lo <= soi <= hi
            if cycle >= FIRST_COMMANDED_CYCLE and source != COMMANDED:
                kinds = [f.kind for f in soak.faults if run.sim_time(f.start_wall) <= t]
                key = kinds[-1] if kinds else "none"
                missed_by_kind[key] = missed_by_kind.get(key, 0) + 1
    recovery: dict[str, list[int | None]] = {kind: [] for kind in FAULT_KINDS}
    for fault in soak.faults:
        if fault.kind == "engine_restart":
            run, rows = next((r, rows) for r, rows in runs if r.ready_wall >= fault.start_wall)
            recovery[fault.kind].append(recovery_cycles(rows, FIRST_COMMANDED_CYCLE))
            continue
        run, rows = next((r, rows) for r, rows in reversed(runs) if r.ready_wall <= fault.end_wall)
        cycle = _cycle_at(rows, run.sim_time(fault.end_wall))
        recovery[fault.kind].append(None if cycle is None else recovery_cycles(rows, cycle))
    return {
        "minutes": round(soak.duration_s / 60.0, 2),
        "period_s": soak.period_s,
        "law": soak.law,
        "faults": {kind: sum(f.kind == kind for f in soak.faults) for kind in FAULT_KINDS},
        "combustion_frames_sent": sent,
        "frames_lost": lost,
        "commands_missed": dict(sorted(missed_by_kind.items())),
        "recovery_cycles": recovery,
        "fuzz_frames_tried": soak.fuzz_frames,
        "crashes": soak.crashes,
        "soi_applied": applied,
        "unsafe_soi_applied": unsafe,
        "soi_window_cad": [lo, hi],
        "engine_runs": len(soak.engines),
        "controller_runs": len(soak.controllers),
    }


def format_report(report: dict[str, Any]) -> str:
    """The report as a Markdown table (one row per figure)."""

    def cycles(values: list[int | None]) -> str:
        if not values:
            return "—"
        shown = ["never" if v is None else str(v) for v in values]
        known = [v for v in values if v is not None]
        return f"max {max(known)} ({', '.join(shown)})" if known else ", ".join(shown)

    crashes = "; ".join(report["crashes"])
    rows = [
        ("session", f"{report['minutes']} min realtime, a fault every {report['period_s']:g} s, "
                    f"law {report['law']}"),
        ("faults injected", ", ".join(f"{k} {v}" for k, v in report["faults"].items())),
        ("COMBUSTION frames sent / lost", f"{report['combustion_frames_sent']} / {report['frames_lost']}"),
        ("commands missed, by the fault before them",
         ", ".join(f"{k} {v}" for k, v in report["commands_missed"].items()) or "0"),
        *[(f"recovery cycles after {kind.replace('_', ' ')}", cycles(report["recovery_cycles"][kind]))
          for kind in FAULT_KINDS],
        ("fuzz frames tried", str(report["fuzz_frames_tried"])),
        ("crashes", str(len(report["crashes"])) + (f" ({crashes})" if crashes else "")),
        ("unsafe SOI applied (outside {:g}..{:g} CAD)".format(*report["soi_window_cad"]),
         f"{report['unsafe_soi_applied']} of {report['soi_applied']}"),
    ]  # fmt: skip
    lines = ["| figure | value |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines)
