"""The closed cycle's work buffers (a mixin of :class:`emulator.plant.cylinder.CylinderModel`): scratch
arrays of the pressure-grid passes and their fixed views, made once per model and rebuilt, never copied,
for a copy or a pickle of it (``copy.deepcopy`` of a numpy view is an array of its own, no longer a
window into its base: a copied model would compute from stale or uninitialised memory)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: The attributes :meth:`WorkBuffers._make_work_buffers` sets.
_WORK_BUFFERS = frozenset(
    ("_both", "_u", "_step", "_acc", "_bdq", "_z_sw")
)


class WorkBuffers:
    """Scratch arrays of :meth:`CylinderModel.cycle` (they hold nothing from one cycle to the next)."""

    n: int  #: pressure-grid points
    _i_gamma: int  #: grid index of the gamma switch

    def _make_work_buffers(self) -> None:
        n = self.n
        self._both = np.empty(2 * n)  # P3 (points 0..n-1) and 1 - g P_mot (n..2n-1)
        self._u = np.empty(n)  # fired Woschni factor per point
        self._step, self._acc, self._bdq = np.empty(n - 1), np.empty(n - 1), np.empty(n - 1)  # per step
        self._z_sw = np.empty(n - self._i_gamma)  # Woschni combustion term from the gamma switch

    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if k not in _WORK_BUFFERS}
        state["_nb_bufs"], state["_soi_cache"] = {}, {}  # burn-grid buffers (the SOI cache holds them too)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._make_work_buffers()
