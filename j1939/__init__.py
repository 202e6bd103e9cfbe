"""J1939 network services for any node of the bus: address claim (J1939-81), request and
acknowledgement (J1939-21), diagnostics DM1/DM2/DM3/DM11 (J1939-73) and the broadcast transport
protocol (BAM, J1939-21).

A node hooks :class:`J1939Services` in with a few lines: every received frame goes to
:meth:`J1939Services.on_frame` first (it returns ``True`` when the frame was a service frame and is
consumed), :meth:`J1939Services.poll` with the node's clock returns the service frames due, and the
node sends its normal traffic only while :attr:`J1939Services.may_transmit` (the claim settled) and
from :attr:`J1939Services.address`. Every layout comes from the DBC (:mod:`dbc`), the DTC table from
``dbc/dtc.yaml`` (:mod:`j1939.dtc`). Nothing here reads a clock: ``now`` is passed in (simulated time
in lockstep, wall time in realtime).
"""

from .claim import AddressClaim, ClaimState
from .diagnostics import ActiveDtc, Diagnostics, Lamp
from .dtc import DtcEntry, DtcTable, DtcTableError, load_dtc_table
from .name import Name
from .services import Identification, J1939Services
from .tp import BamReassembler, BamSender

__all__ = [
    "ActiveDtc",
    "AddressClaim",
    "BamReassembler",
    "BamSender",
    "ClaimState",
    "Diagnostics",
    "DtcEntry",
    "DtcTable",
    "DtcTableError",
    "Identification",
    "J1939Services",
    "Lamp",
    "Name",
    "load_dtc_table",
]
