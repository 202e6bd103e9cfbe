"""The closed cycle's work buffers (a mixin of :class:`emulator.plant.cylinder.CylinderModel`): scratch
arrays of the pressure-grid passes and their fixed views, made once per model and rebuilt, never copied,
for a copy or a pickle of it (``copy.deepcopy`` of a numpy view is an array of its own, no longer a
window into its base: a copied model would compute from stale or uninitialised memory)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: The attributes :meth:`WorkBuffers._make_work_buffers` sets.
_WORK_BUFFERS = frozenset(
    ("_both", "_p3", "_u", "_t1", "_t2", "_u1", "_u0", "_step", "_acc", "_p3_sw", "_pm_sw", "_u_sw", "_z_sw")
)


class WorkBuffers:
    """Scratch arrays of :meth:`CylinderModel.cycle` (they hold nothing from one cycle to the next)."""

    n: int  #: pressure-grid points
    _i_gamma: int  #: grid index of the gamma switch

    def _make_work_buffers(self) -> None:
        n = self.n
        self._both = np.empty(2 * n)
        self._p3, self._u, self._t1, self._t2 = self._both[:n], np.empty(n), np.empty(n), np.empty(n)
        self._u1, self._u0 = self._u[1:], self._u[:-1]
        self._step, self._acc = np.empty(n - 1), np.empty(n - 1)
        ig = self._i_gamma
        self._p3_sw, self._pm_sw, self._u_sw = self._p3[ig:], self._both[n + ig :], self._u[ig:]
        self._z_sw = np.empty(n - ig)

    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if k not in _WORK_BUFFERS}
        state["_nb_bufs"], state["_soi_cache"] = {}, {}  # burn-grid buffers (the SOI cache holds them too)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._make_work_buffers()
