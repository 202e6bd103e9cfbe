"""The engine node's transmit path (a mixin of :class:`emulator.node.EngineNode`): every frame is
queued, in order; lockstep flushes before each wait for a command (and every :data:`TX_BATCH`
frames), realtime at the deadline of the event that produced the frames.

Realtime computes an event that is not a latch :data:`PREPARE_LEAD_S` before its deadline (the plant's
state at simulated time t does not depend on what the bus brings: received commands act only at a
latch), then sends its frames at the deadline, the last :data:`RELEASE_SPIN_S` of the wait polling the
bus instead of sleeping (only where the process may use more than one CPU: :func:`polling_windows`).
A frame's lateness is its actual send time past its deadline. A latch waits for its own deadline, so a
command may come until then. A frame received between an event's computation and its release is logged
with that event's simulated time (at most :data:`PREPARE_LEAD_S` x the time scale after it came; the
log keeps wire order). Frames from the claimed J1939 address are checked again at the release: a
contending claim handled meanwhile may have taken the address (J1939-81: the loser stays silent).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import can

from common.sched import usable_cpus

from .rxpath import COMMAND_POLL_S, SimMode

TX_BATCH = 64  #: lockstep: frames queued before a flush (a wait for a command always flushes first)
#: realtime: an event that is not a latch is computed this many wall seconds before its deadline and
#: its frames sent at the deadline (a latch waits for its deadline: a command may come until then)
PREPARE_LEAD_S = 0.0005
#: realtime: the last wall seconds before a release are spent polling the bus instead of sleeping in
#: ``select`` (which wakes 40-180 us late on this VM's timer even under SCHED_FIFO)
RELEASE_SPIN_S = 0.0002


def polling_windows() -> tuple[float, float]:
    """(:data:`RELEASE_SPIN_S`, :data:`COMMAND_POLL_S`) where this process may run on more than one CPU,
    else (0, 0): on one CPU a polling node only keeps the peer it waits for from running."""
    return (RELEASE_SPIN_S, COMMAND_POLL_S) if usable_cpus() > 1 else (0.0, 0.0)


class Queued(NamedTuple):
    """A frame waiting in the transmit queue."""

    name: str
    msg: can.Message
    key: tuple[int, int] | None  #: (cylinder, cycle) of a COMBUSTION frame (its send time is kept)
    lateness: list[float] | None  #: realtime: where the frame's send time past its deadline goes
    claimed: bool = False  #: sent from the J1939 address claimed: checked again when it is released


class TransmitPath:
    """The queue of frames to send, its flushes and the realtime release (see the module docstring)."""

    bus: Any
    mode: SimMode
    clock: Callable[[], float]
    listener: can.Listener | None
    stats: Any
    _txq: list[Queued]
    j1939: Any
    j1939_now: Callable[[], float]
    stop: Any
    _report_sent_wall: dict[tuple[int, int], float]
    _command_poll_until: float
    _release_spin_s: float  #: realtime: polling before a release, s (:func:`polling_windows`)
    _command_poll_s: float  #: realtime: polling after a COMBUSTION frame for its command, s
    _wall_deadline: Callable[[float], float]
    _receive_until: Callable[..., int]

    def _transmit(
        self,
        name: str,
        msg: can.Message,
        key: tuple[int, int] | None,
        lateness: list[float] | None = None,
        claimed: bool = False,
    ) -> None:
        """Queue a frame (order kept). Lockstep flushes before every wait (a burst of sends costs a
        fraction of the same sends spread out: each would wake the receiver); realtime at the
        deadline of the event that produced it (:meth:`_release`)."""
        realtime = self.mode is SimMode.REALTIME
        self._txq.append(Queued(name, msg, key, lateness if realtime else None, claimed))
        if self.mode is SimMode.LOCKSTEP and len(self._txq) >= TX_BATCH:
            self._flush()

    def _release(self, t_sim: float) -> None:
        """Realtime: the frames an event computed ahead (:data:`PREPARE_LEAD_S`) go out at its
        deadline, in one write where the transport can; frames received meanwhile are handled."""
        deadline = self._wall_deadline(t_sim)
        self._receive_until(deadline, keep_time=True, poll_from=deadline - self._release_spin_s)
        if self.j1939 is not None:  # a claim handled meanwhile may have taken our address (J1939-81)
            now = self.j1939_now()
            self._txq[:] = [
                q for q in self._txq if not q.claimed or self.j1939.outgoing(q.msg, now) is not None
            ]
        self._flush()

    def _sent(
        self, name: str, msg: can.Message, key: tuple[int, int] | None, lateness: list[float] | None
    ) -> None:
        """A frame the transport took: counted, logged, its lateness and a COMBUSTION's send time
        kept; the log records only what the transport took."""
        if lateness is not None and not self.stop.is_set():  # a stop releases early: not a lateness
            lateness.append(self._lateness(msg.timestamp))
        self.stats.sent[name] += 1
        if self.listener is not None:
            self.listener.on_message_received(msg)
        if key is not None:
            self._report_sent_wall[key] = now = self.clock()
            if self.mode is SimMode.REALTIME:
                self._command_poll_until = now + self._command_poll_s
            if len(self._report_sent_wall) > 64:
                self._report_sent_wall.pop(next(iter(self._report_sent_wall)))

    def _flush(self) -> None:
        """Send the queued frames in order: in one write where the transport can
        (:meth:`transport.ResilientBus.send_many`), else one ``send`` each (a bus with ``send`` only)."""
        if not self._txq:
            return
        send_many = getattr(self.bus, "send_many", None)
        if send_many is None:
            taken = [self.bus.send(q.msg) for q in self._txq]
        else:
            taken = send_many([q.msg for q in self._txq])
        for q, ok in zip(self._txq, taken, strict=True):
            if ok:
                self._sent(q.name, q.msg, q.key, q.lateness)
        self._txq.clear()

    def _lateness(self, t_sim: float) -> float:
        """Wall seconds now is past the deadline of simulated time ``t_sim``."""
        return self.clock() - self._wall_deadline(t_sim)
