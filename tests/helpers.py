"""Helpers for tests that read the nodes' bus logs. (Tests that run the nodes as real processes use
:class:`bench.nodes.NodeProcess`: readiness and the end of a run from the status channel.)"""

from __future__ import annotations

from pathlib import Path


def combustion_rows(log: str | Path) -> list[tuple[int, int, float, float]]:
    """(cylinder, cycle, CA50 CAD, applied SOI CAD) of every COMBUSTION frame in a bus log, in order."""
    import can

    from dbc import Codec

    codec = Codec.default()
    rows = []
    with can.LogReader(str(log)) as reader:
        for msg in reader:
            if codec.name_of(msg.arbitration_id) == "COMBUSTION":
                s = codec.decode(msg).signals
                rows.append((int(s["Cylinder"]), int(s["Cycle"]), float(s["CA50"]), float(s["SOI"])))
    return rows
