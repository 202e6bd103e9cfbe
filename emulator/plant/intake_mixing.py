"""Intake EGR distribution: EGR mixer, plug-flow transport along the intake rail, runner maldistribution.

Geometry (all volumes in ``maxxforce13.yaml``, section ``intake_mixing``): the EGR jet enters the charge-air
duct at the mixer; downstream of it a well-mixed zone (``mixer_volume_m3``) whose EGR fraction ``x_mz`` is an
air-path state (same first-order law as the W-E O2 fraction X_O,im, integrated in ``AirPath._run``); then the
rail, a plug-flow pipe with the runners tapped along it, and the runners themselves.

Transport delay: every substep the intake volume flow Q = W_ei R_a T_im / p_im is integrated into a cumulative
volume V(t). The rail segment between runner j-1 and j carries (1 - (j-1)/n) of the flow and a runner 1/n of
it, so a parcel reaches runner k after the cumulative (total-flow) volume

    V_k = sum_{j <= pos_k} (V_rail / n) / (1 - (j-1)/n) + n V_runner

has passed: the runner reads the mixing-zone history at V(t) - V_k (linear interpolation), i.e. a delay
V_k / Q for a steady flow, longer at low flow, and the far runners see a change last.

Maldistribution (relative offsets d_k, zero mean over the runners, so the runner mean equals the
mixing-zone EGR fraction and, in steady state, W_egr / (W_c + W_egr)):

- near-inlet stratification: d_near,k = a_near (1 - 2 (pos_k - 1)/(n - 1)), a_near = near_amp (Q_ref / Q)^k
  (limited to near_amp_max): EGR that has not dispersed across the duct stays on the inlet side, more so at
  low flow (turbulent dispersion grows with Re);
- jet penetration: d_jet,k = jet_amp tanh(ln(J / J_opt) / w) p_k with the EGR/air momentum-flux ratio
  J = (W_egr / W_c)^2 (T_egr / T_air) (D_air / D_egr)^4 and a fixed zero-mean runner pattern p_k: an
  under-penetrating jet (J < J_opt, low EGR) enriches the jet-side runners, an over-penetrating one
  (J > J_opt, high EGR) the far side (Holdeman 1993, jets in confined crossflow).

Both amplitudes are stored with the composition in the transport history, so a runner sees the mixing state
of the gas it receives (during an EGR step the near runners change first).

The substeps and the history reads run compiled (:func:`~._air_kernels.mixing_substeps`,
:func:`~._air_kernels.history_read`) on the history kept in float64 arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ._air_kernels import amplitudes, history_read, make_room, mixing_substeps
from .config import IntakeMixing as IntakeMixingParams

_CAP = 4096  #: initial entries of the transport history


class IntakeMixing:
    """Per-runner EGR fraction from the mixing-zone EGR fraction through transport and maldistribution.

    Parameters
    ----------
    m : IntakeMixingParams
        Geometry and maldistribution constants (``cfg.intake_mixing``).
    n_cyl : int
        Number of cylinders (runners).
    R_a : float
        Gas constant of the charge, J/(kg K).
    """

    __slots__ = ("m", "n", "R_a", "v_eq", "v_max", "near_pattern", "jet_pattern", "_ar4", "_iJopt", "_iw",
                 "V", "Q", "_vc", "_hist", "_ix", "_k", "_x")

    def __init__(self, m: IntakeMixingParams, n_cyl: int, R_a: float) -> None:
        self.m, self.n, self.R_a = m, n_cyl, R_a
        seg = m.rail_volume_m3 / n_cyl
        cum = [0.0]
        for j in range(1, n_cyl + 1):
            cum.append(cum[-1] + seg / (1.0 - (j - 1) / n_cyl))
        #: equivalent plug volume (at the total intake flow) from the mixing zone to each runner's valve, m3
        self.v_eq = tuple(cum[pos] + n_cyl * m.runner_volume_m3 for pos in m.runner_position)
        self.v_max = max(self.v_eq)
        #: near-inlet stratification pattern: +1 nearest the EGR inlet .. -1 farthest
        self.near_pattern = tuple(1.0 - 2.0 * (pos - 1) / (n_cyl - 1) for pos in m.runner_position)
        self.jet_pattern = tuple(m.jet_pattern)
        self._ar4 = (m.air_duct_diameter_m / m.egr_inlet_diameter_m) ** 4
        self._iJopt = 1.0 / m.jet_J_opt
        self._iw = 1.0 / m.jet_J_width
        self.V = 0.0  #: cumulative intake volume through the rail, m3
        self.Q = 0.0  #: last intake volume flow, m3/s
        #: transport history: cumulative volume (m3) and (x_mz, a_near, a_jet) per entry, entries ix[0]:ix[1]
        self._vc = np.empty(_CAP)
        self._hist = np.empty((_CAP, 3))
        self._vc[:2] = (-1e30, 0.0)
        self._hist[:2] = (0.0, 0.0, -m.jet_amp)
        self._ix = np.array([0, 2], dtype=np.int64)
        self._k = np.array((m.near_amp, m.near_ref_flow_m3_s, m.near_flow_exp, m.near_amp_max, m.jet_amp,
                            self._ar4, self._iJopt, self._iw), dtype=float)
        self._x = np.empty(2)

    def amplitudes(self, Q: float, W_c: float, W_egr: float, T_air: float,
                   T_egr: float) -> tuple[float, float]:
        """Maldistribution amplitudes (a_near, a_jet), -, at intake volume flow ``Q`` (m3/s), fresh-air and
        EGR flows (kg/s) and cooled air / cooled EGR temperatures (K); what :meth:`step` stores."""
        return amplitudes(self._k, Q, W_c, W_egr, T_air, T_egr)

    def step(self, h: float, p_im: float, T_im: float, W_c: float, W_egr: float, W_ei: float, W_t: float,
             T_em: float, X_Oim: float, X_Oem: float, x_mz: float, T_cac: float, T_egr: float,
             p_em: float | None = None) -> None:
        """Air-path substep observer: advance the transport history by ``h`` seconds (SI arguments;
        ``p_em`` is part of the hooks' common signature and not used here)."""
        self.run(h, np.array([[p_im, T_im, W_c, W_egr, W_ei, W_t, T_em, X_Oim, X_Oem, x_mz, T_cac, T_egr,
                               0.0 if p_em is None else p_em]]))

    def run(self, h: float, trace: np.ndarray) -> None:
        """Air-path hook: :meth:`step` for every row of ``trace`` (columns
        :data:`~._air_kernels.TRACE_COLUMNS`), in order: the intake volume flow Q = W_ei R_a T_im / p_im
        integrated into V, the entry (V, x_mz, amplitudes at the cooled air / EGR temperatures) appended;
        beyond 2048 entries those more than 1.5 v_max behind are dropped."""
        n = trace.shape[0]
        if self._ix[1] + n > self._vc.shape[0]:
            self._vc, self._hist = make_room(self._ix, n, self._vc, self._hist)
        x = self._x
        x[0], x[1] = self.V, self.Q
        mixing_substeps(h, trace, self._k, self.R_a, self.v_max, x, self._vc, self._hist, self._ix)
        self.V, self.Q = x.tolist()

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """The stored transport history (views): cumulative volume per entry (m3) and (x_mz, a_near,
        a_jet) rows, oldest first."""
        lo, hi = self._ix
        return self._vc[lo:hi], self._hist[lo:hi]

    def _read(self, v_back: float) -> tuple[float, float, float]:
        """(x, a_near, a_jet) of the gas that left the mixing zone ``v_back`` m3 of intake flow ago."""
        return history_read(self._vc, self._hist, self._ix, self.V - v_back)

    def runner_egr(self, i: int) -> float:
        """EGR mass fraction of the gas entering runner ``i`` (0-based cylinder index) now, -."""
        x, a_near, a_jet = self._read(self.v_eq[i])
        e = x * (1.0 + a_near * self.near_pattern[i] + a_jet * self.jet_pattern[i])
        return 0.0 if e < 0.0 else (0.95 if e > 0.95 else e)

    def delay_s(self, i: int) -> float:
        """Transport delay from the mixing zone to runner ``i`` (0-based) at the last intake flow, s."""
        return self.v_eq[i] / self.Q if self.Q > 0.0 else math.inf

