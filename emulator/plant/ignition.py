"""Ignition delay: start of combustion from the knock integral of 1/tau over the dynamic p, T after SOI.

tau = A phi^-a p^-n exp(Ea/T) (X_O2/0.232)^-k (Assanis et al. 2003, with an O2 term); SOC is where
integral(1/tau dt) from SOI reaches one. The motored-with-loss pressure is linear in three precomputed grid
traces (``cylinder.py``): ``p_i = c0 M0_i + c1 M1_i + c2 M2_i``, and T follows from p V through the
charge's mass and gas constant, so 1/tau = k p^n exp(-Ea m R / (p V)).
"""

from __future__ import annotations

import math

import numpy as np

from ._cycle_kernels import knock_window

WINDOW_CAD = 24.0  #: first knock-integral window after SOI, CAD, as a scalar loop (then vectorised to EVO)


class KnockIntegral:
    """The knock integral on a cylinder model's pressure grid.

    :param th: grid angles, CAD aTDC; :param inv_v: 1/V on the grid, 1/m3; :param basis: (3, n) pressure
    traces M0, M1, M2; :param dth: grid step, CAD; :param tau_p_exp: pressure exponent n of the delay law.
    """

    def __init__(
        self, th: np.ndarray, inv_v: np.ndarray, basis: np.ndarray, dth: float, tau_p_exp: float
    ) -> None:
        self.n, self.dth, self.tau_p_exp = int(th.size), float(dth), float(tau_p_exp)
        self.window_steps = max(2, int(math.ceil(WINDOW_CAD / self.dth)))
        self._M_m, self._invV = basis, inv_v
        self._th_l = th.tolist()

    def soc(
        self, i0: int, soi_cad: float, c0: float, c1: float, c2: float, h: float, ea_mr: float
    ) -> float | None:
        """SOC (CAD aTDC) from the knock integral of 1/tau, trapezoidal on the grid, from the SOI cell.

        The motored-with-loss pressure at point i is ``c0 M0_i + c1 M1_i + c2 M2_i`` (Pa) and
        ``1/tau = k p^tau_p exp(-ea_mr / (p V))`` with ``h = k dth / 2``. The integral at SOI is interpolated
        linearly in its cell; SOC is where it has grown by one, interpolated linearly in its cell.
        Typical delays take a few cells, so a compiled scalar loop (:func:`_cycle_kernels.knock_window`)
        is used for the first ``window_steps`` cells and a vectorised numpy pass for the rest. Returns None
        if the charge does not ignite before EVO.
        """
        n, dth, tp = self.n, self.dth, self.tau_p_exp
        i_stop = min(n - 1, i0 + self.window_steps)
        frac = (soi_cad - self._th_l[i0]) / dth  # SOI's fraction of its cell
        i, acc, prev, target = knock_window(self._M_m, self._invV, i0, frac, c0, c1, c2, h, ea_mr, tp, i_stop)
        if acc < target:
            if i >= n - 1:
                return None
            M = self._M_m[:, i:]
            pv = c0 * M[0] + c1 * M[1] + c2 * M[2]
            r = np.exp(tp * np.log(pv) - ea_mr * self._invV[i:] / pv)
            integ = acc + np.add.accumulate((r[1:] + r[:-1]) * h)
            jr = int(integ.searchsorted(target))
            if jr >= integ.size:
                return None
            prev = float(integ[jr - 1]) if jr > 0 else acc
            acc = float(integ[jr])
            i += jr + 1
        return self._th_l[i - 1] + (target - prev) / (acc - prev) * dth

