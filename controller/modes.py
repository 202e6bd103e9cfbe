"""The controller's wire enums and its law names.

:class:`Mode` is the DBC's value table of ``SOI_CMD.Mode`` / ``CTRL_STATUS.Mode`` (the member names
are the table's names in UPPER_SNAKE case; a test reads the DBC and checks it); :class:`Fault` is
the bit layout of ``CTRL_STATUS.Faults`` as the DBC's comment on that signal describes it.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag, StrEnum

__all__ = ["Fault", "LawName", "Mode"]


class Mode(IntEnum):
    """Control mode of one cylinder (values are on the wire; do not renumber)."""

    NONE = 0
    ADAPTIVE = 1
    FEEDFORWARD = 2
    PID = 3
    FF_FALLBACK = 4
    FEEDFORWARD_FALLBACK = 4  #: the DBC's name ("FeedforwardFallback") of FF_FALLBACK
    HOLD = 5
    HYBRID = 6  #: feedforward model plus the Kalman offset observer (controller.hybrid)


class Fault(IntFlag):
    """Fault bits of one cylinder's command (values are on the wire; do not renumber)."""

    NONE = 0
    SENSOR_STALE = 1
    CA50_STALE = 2
    CA50_E2E = 4
    SATURATED = 8
    RATE_LIMITED = 16
    FIRING_ORDER = 32  #: COMBUSTION frames arrive in another order than the configured firing_order


class LawName(StrEnum):
    """Selectable law."""

    ADAPTIVE = "adaptive"
    FEEDFORWARD = "feedforward"
    PID = "pid"
    HYBRID = "hybrid"
