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
"""

from __future__ import annotations

import math
from bisect import bisect_left

from .config import IntakeMixing as IntakeMixingParams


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
                 "V", "Q", "_vc", "_hist", "_k")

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
        self._vc = [-1e30, 0.0]
        self._hist = [(0.0, 0.0, -m.jet_amp), (0.0, 0.0, -m.jet_amp)]  #: (x_mz, a_near, a_jet) per entry
        self._k = (m.near_amp, m.near_ref_flow_m3_s, m.near_flow_exp, m.near_amp_max, m.jet_amp, self._ar4,
                   self._iJopt, self._iw)

    def amplitudes(self, Q: float, W_c: float, W_egr: float, T_air: float,
                   T_egr: float) -> tuple[float, float]:
        """Maldistribution amplitudes (a_near, a_jet), -, at intake volume flow ``Q`` (m3/s), fresh-air and
        EGR flows (kg/s) and cooled air / cooled EGR temperatures (K); what :meth:`step` stores."""
        return _amplitudes(self._k, Q, W_c, W_egr, T_air, T_egr)

    def step(self, h: float, p_im: float, T_im: float, W_c: float, W_egr: float, W_ei: float, W_t: float,
             T_em: float, X_Oim: float, X_Oem: float, x_mz: float, T_cac: float, T_egr: float,
             p_em: float | None = None) -> None:
        """Air-path substep observer: advance the transport history by ``h`` seconds (SI arguments;
        ``p_em`` is part of the hooks' common signature and not used here)."""
        Q = W_ei * self.R_a * T_im / p_im
        self.Q = Q
        V = self.V + Q * h
        self.V = V
        a_near, a_jet = _amplitudes(self._k, Q, W_c, W_egr, T_cac, T_egr)
        vc = self._vc
        vc.append(V)
        self._hist.append((x_mz, a_near, a_jet))
        if len(vc) > 2048:
            cut = bisect_left(vc, V - 1.5 * self.v_max) - 2
            if cut > 0:
                del vc[:cut], self._hist[:cut]

    def _read(self, v_back: float) -> tuple[float, float, float]:
        """(x, a_near, a_jet) of the gas that left the mixing zone ``v_back`` m3 of intake flow ago."""
        vc = self._vc
        tgt = self.V - v_back
        k = bisect_left(vc, tgt)
        if k >= len(vc):
            k = len(vc) - 1
        if k == 0:
            return self._hist[0]
        v0, v1 = vc[k - 1], vc[k]
        f = (tgt - v0) / (v1 - v0) if v1 > v0 else 1.0
        x0, an0, aj0 = self._hist[k - 1]
        x1, an1, aj1 = self._hist[k]
        return x0 + f * (x1 - x0), an0 + f * (an1 - an0), aj0 + f * (aj1 - aj0)

    def runner_egr(self, i: int) -> float:
        """EGR mass fraction of the gas entering runner ``i`` (0-based cylinder index) now, -."""
        x, a_near, a_jet = self._read(self.v_eq[i])
        e = x * (1.0 + a_near * self.near_pattern[i] + a_jet * self.jet_pattern[i])
        return 0.0 if e < 0.0 else (0.95 if e > 0.95 else e)

    def delay_s(self, i: int) -> float:
        """Transport delay from the mixing zone to runner ``i`` (0-based) at the last intake flow, s."""
        return self.v_eq[i] / self.Q if self.Q > 0.0 else math.inf


def _amplitudes(k: tuple[float, ...], Q: float, W_c: float, W_egr: float, T_air: float,
                T_egr: float) -> tuple[float, float]:
    """(a_near, a_jet) with the constants ``k`` of :class:`IntakeMixing` (a plain function: it runs every
    air-path substep). a_near = near_amp (Q_ref / Q)^k <= near_amp_max; a_jet = jet_amp tanh(ln(J/J_opt)/w),
    -jet_amp without EGR, +jet_amp (the J -> inf limit) for EGR into stalled fresh air (W_c <= 0: the
    compressor map gives W_c = 0 off its map)."""
    near_amp, Q_ref, k_near, near_max, jet_amp, ar4, iJopt, iw = k
    a_near = near_amp * (Q_ref / Q) ** k_near if Q > 1e-6 else near_max
    if a_near > near_max:
        a_near = near_max
    if W_egr <= 1e-9:
        a_jet = -jet_amp
    elif W_c <= 0.0:
        a_jet = jet_amp
    else:
        r = W_egr / W_c
        a_jet = jet_amp * math.tanh(math.log(r * r * (T_egr / T_air) * ar4 * iJopt) * iw)
    return a_near, a_jet
