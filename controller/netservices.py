"""The controller node's J1939 glue (a mixin of :class:`controller.node.ControllerNode`): the
services and their clock, the start-up claim, the engine's claimed address, addressing and holding
what the node sends, the controller's DTCs."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import can

from dbc import j1939 as ids
from j1939 import Diagnostics, DtcTable, J1939Services, load_dtc_table
from j1939.config import J1939Config

from .modes import Fault

if TYPE_CHECKING:
    from dbc import Codec


class ControllerServices:
    """J1939 services of the controller node (see the module docstring)."""

    codec: Codec
    config: Any
    stats: Any
    stop: Any
    poll: Callable[..., bool]  #: the node's loop step
    _put: Callable[[can.Message], None]  #: the node's bus send

    def _init_j1939(
        self, config: J1939Config | None, dtc_table: DtcTable | None, clock: Callable[[], float]
    ) -> None:
        """The services of ``config`` (``None``: the node runs without J1939 services, e.g. a replay)."""
        self.j1939_clock = clock  #: the J1939 services' clock (in process: the engine's simulated one)
        self.j1939: J1939Services | None = None
        self._j1939_due = -math.inf  #: when the services next have something to send
        self._engine_default = self.codec.node_addresses["ENGINE"]
        if config is not None:
            self._diagnostics = Diagnostics(self.codec)
            self._dtc = (dtc_table or load_dtc_table()).controller
            self.j1939 = J1939Services(self.codec, config, self.config.source_address,
                                       diagnostics=self._diagnostics,
                                       transmits=("SOI_CMD", "CTRL_STATUS"))  # fmt: skip

    def start(self) -> None:
        """Claim the source address and wait until the claim settles (J1939-81), handling frames;
        returns at once without J1939 services, at a Cannot Claim or when :attr:`stop` is set."""
        while self.j1939 is not None and not self.stop.is_set() and self.j1939.address is not None:
            if self.j1939.may_transmit(self.j1939_clock()):
                return
            self.poll(0.01)

    def engine_address(self) -> int:
        """The engine's address: its claim (NAME function engine), else the DBC's."""
        claimed = self.j1939.peer_address() if self.j1939 is not None else None
        return self._engine_default if claimed is None else claimed

    def _poll_services(self) -> None:
        """Send what the J1939 services have due."""
        if self.j1939 is not None and (now := self.j1939_clock()) >= self._j1939_due:
            for frame in self.j1939.poll(now):
                self._put(frame)
            due = self.j1939.next_due()
            self._j1939_due = math.inf if due is None else due

    def _addressed(self, name: str, msg: can.Message) -> bool:
        """Address ``msg`` (SOI_CMD to the engine that claimed) and offer it to the services:
        False when it is held back (no normal traffic before the claim settles, J1939-81)."""
        assert self.j1939 is not None
        if name == "SOI_CMD":
            msg.arbitration_id = ids.with_destination(msg.arbitration_id, self.engine_address())
        if self.j1939.outgoing(msg, self.j1939_clock()) is None:
            self.stats.held_before_claim += 1
            return False
        return True

    def _diagnose(self, cylinder: int, faults: Fault) -> None:
        """The DTCs of this command's fault bits (``dbc/dtc.yaml``, section ``controller``)."""
        now, diag, dtc = self.j1939_clock(), self._diagnostics, self._dtc
        diag.set(dtc.ca50_stale, Fault.CA50_STALE in faults, now, cylinder=cylinder)
        diag.set(dtc.sensors_stale, Fault.SENSOR_STALE in faults, now)
        if Fault.CA50_E2E in faults:
            diag.event(dtc.combustion_e2e, now, cylinder=cylinder)

    def _to_others(self) -> Counter[str]:
        """PDU1 frames addressed to another node (the J1939 services drop them unread)."""
        count = self.j1939.stats["to_other_nodes"] if self.j1939 is not None else 0
        return Counter({"to_other_nodes": count} if count else {})
