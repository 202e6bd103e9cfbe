"""The engine node's receive path and clock (a mixin of :class:`emulator.node.EngineNode`):
realtime waits that keep the schedule (a tick reads only what it can finish before its deadline,
so a flood cannot delay the next frame), and the bounded drain lockstep reads at each latch."""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from typing import Any

import can

RX_DRAIN_MAX = 8  #: lockstep: frames read at most at a latch before it waits for its command
RX_LATE_MAX = 2  #: realtime: frames read after the deadline by a tick that had no time to read
RX_COST_GAIN = 0.05  #: weight of a new sample in the running estimate of one received frame's cost
RX_GUARD_MAX_S = 0.002  #: the most a tick stops reading before its deadline, s
#: realtime: after a COMBUSTION frame is sent, the bus is polled (not slept on) this long, s, or until
#: the command it asks for comes: the command meets a running node, not one the kernel must wake
COMMAND_POLL_S = 0.001


class SimMode(enum.IntEnum):
    REALTIME = 0
    LOCKSTEP = 1


class ReceivePath:
    """Time and the bounded receive path of the engine node (see the module docstring)."""

    bus: Any
    clock: Callable[[], float]
    stop: Any
    mode: SimMode
    time_scale: float
    _wall0: float
    _rx_cost_s: float
    _command_poll_until: float  #: realtime: poll for the command a COMBUSTION frame asks for until then
    _on_frame: Callable[[can.Message], None]

    # -- time ------------------------------------------------------------------------------------
    def _wall_deadline(self, t_sim: float) -> float:
        return self._wall0 + t_sim / self.time_scale

    def _wait_until(self, t_sim: float, lead_s: float = 0.0) -> None:
        """Realtime: receive until ``lead_s`` wall seconds before the deadline of ``t_sim``."""
        if self.mode is SimMode.LOCKSTEP:
            return  # lockstep reads the bus at each latch (the only place a received frame matters)
        if self._receive_until(self._wall_deadline(t_sim) - lead_s, keep_time=True) == 0:
            self._drain(RX_LATE_MAX)  # late already: still take what came, but only a little

    def _receive_until(
        self,
        deadline_wall: float,
        done: Callable[[], bool] = lambda: False,
        *,
        keep_time: bool = False,
        poll_from: float = math.inf,
    ) -> int:
        """Handle received frames until the wall-clock deadline, ``done()`` or a stop request; returns
        how many. ``keep_time``: start no frame that would not be done by the deadline. From the wall
        time ``poll_from`` on, and until ``_command_poll_until`` (realtime, :data:`COMMAND_POLL_S` after
        a COMBUSTION frame, or until its command came), it polls (``recv(0)``) instead of sleeping; a
        clock that does not move (a test's) makes it sleep again."""
        handled, last, still = 0, -math.inf, 0
        while not done() and not self.stop.is_set():
            start = self.clock()
            still, last = (still + 1 if start == last else 0), start
            remaining = deadline_wall - start
            if remaining <= 0:
                break
            spinning = start >= poll_from  # the last stretch before a deadline: no frame it cannot finish
            if keep_time and (handled or spinning) and remaining < min(1.5 * self._rx_cost_s, RX_GUARD_MAX_S):
                self._wait_out(deadline_wall)
                break
            poll = (spinning or start < self._command_poll_until) and still < 100
            wake = deadline_wall if spinning else min(deadline_wall, poll_from)  # a sleep ends by then
            msg = self.bus.recv(0.0 if poll else min(wake - start, 0.05))
            if msg is not None:
                self._on_frame(msg)
                handled += 1
                if keep_time and not spinning:
                    cost = self.clock() - start  # a frame waiting in the socket: read and handle
                    if cost < 0.5 * remaining:
                        self._rx_cost_s += RX_COST_GAIN * (cost - self._rx_cost_s)
        return handled

    def _wait_out(self, deadline_wall: float) -> None:
        """Spin until the deadline (at most :data:`RX_GUARD_MAX_S`: a sleep this short overshoots by
        milliseconds on a coarse timer); a clock that does not move (a test's) ends it at once."""
        last, still = self.clock(), 0
        while (now := self.clock()) < deadline_wall and still < 100:
            still = still + 1 if now == last else 0
            last = now

    def _drain(self, limit: int = RX_DRAIN_MAX) -> None:
        """Handle the frames already received, at most ``limit`` of them (a flood never ends)."""
        for _ in range(limit):
            msg = self.bus.recv(0.0)
            if msg is None:
                return
            self._on_frame(msg)
