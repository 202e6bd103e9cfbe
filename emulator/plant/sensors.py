"""ECU sensor dynamics: what the production sensors read, before bias and noise.

Every model is a first-order lag discretised exactly for a piecewise-constant input over one air-path
substep (factor 1 - exp(-h/tau)), some behind a flow-dependent plug-flow transport delay. Parameters in
``maxxforce13.yaml``, section ``sensors`` (estimates from plant-physics-v2.md, sensors section):

- MAP: element lag (map_tau_s, 1-5 ms) in series with the ECU filter (map_ecu_filter_s, ~10 ms).
- MAF (hot film, upstream of the compressor, reads W_c): lag maf_tau_s (10-20 ms).
- Intake manifold temperature (sheathed thermocouple): tau = tim_tau_ref_s (W_ref / W_ei)^tim_flow_exp,
  limited to tim_tau_min_s..tim_tau_max_s (forced convection on a cylinder, Nu ~ Re^0.5, so the time
  constant falls with the mass flux).
- Intake UEGO: the mixing-zone O2 fraction X_O,im transported through o2_im_transport_m3 of plug volume at
  the intake volume flow (sensor boss + protection-tube exchange, tens of ms), then the cell lag
  o2_im_t63_s (0.1-0.2 s).
- Exhaust UEGO (after the turbine): X_O,em through o2_em_transport_m3 at the turbine volume flow
  W_t R_e T_em / p_amb, then o2_em_t63_s.
- Exhaust manifold pressure (SPN 1209): first-order lag pem_tau_s on the mean manifold pressure p_em
  (sensing element behind a snubber/cooling tube and the ECU's filter against the blowdown pulses).

Transport delay lines: cumulative volume V(t) = integral of Q dt; the sensor reads the history at
V(t) - V_s (linear interpolation), i.e. a delay V_s / Q in steady flow.
"""

from __future__ import annotations

import math

import numpy as np

from ._air_kernels import make_room, sensor_substeps
from .config import AirPathParams, SensorParams

_CAP = 4096  #: initial entries of a transport line's history


class _DelayLine:
    """Plug-flow transport: value history against cumulative volume; one monotonic reader.

    The history is ``vc[lo:hi]`` (cumulative volume, m3) / ``val[lo:hi]`` with ``ix`` = (lo, hi, k), the
    reader at entry ``lo + k``; ``V`` the cumulative volume so far, m3.
    """

    __slots__ = ("vc", "val", "ix", "V")

    def __init__(self, v0: float) -> None:
        self.vc = np.empty(_CAP)
        self.val = np.empty(_CAP)
        self.vc[:2] = (-1e30, 0.0)
        self.val[:2] = v0
        self.ix = np.array([0, 2, 0], dtype=np.int64)
        self.V = 0.0

    def room(self, n: int) -> None:
        """Make room for ``n`` more entries."""
        if self.ix[1] + n > self.vc.shape[0]:
            self.vc, self.val = make_room(self.ix, n, self.vc, self.val)


class SensorModels:
    """Lagged, delayed sensor readings (true values in, unbiased readings out; SI units).

    The substeps run compiled (:func:`~._air_kernels.sensor_substeps`) on the state packed into an array.

    Parameters
    ----------
    s : SensorParams
        Sensor constants (``cfg.sensors``).
    p : AirPathParams
        Air-path parameters (ambient state and gas constants for the initial readings and volume flows).
    h : float
        Nominal substep, s (lag factors are cached for it; another ``h`` recomputes them).
    """

    __slots__ = ("s", "p", "map_sensor_Pa", "map_Pa", "maf_kg_s", "tim_K", "o2_im", "o2_em", "tim_tau_s",
                 "Q_im", "Q_em", "pem_Pa", "_di", "_de", "_h", "_a", "_x")

    def __init__(self, s: SensorParams, p: AirPathParams, h: float) -> None:
        self.s, self.p = s, p
        self.map_sensor_Pa = p.p_amb  #: MAP element output, Pa
        self.map_Pa = p.p_amb  #: MAP after the ECU filter, Pa
        self.maf_kg_s = 0.0  #: hot-film MAF reading, kg/s
        self.tim_K = p.T_amb  #: intake thermocouple reading, K
        self.o2_im = p.X_Oc  #: intake UEGO reading (O2 mass fraction), -
        self.o2_em = p.X_Oc  #: exhaust UEGO reading (O2 mass fraction), -
        self.pem_Pa = p.p_amb  #: exhaust manifold pressure sensor reading, Pa
        self.tim_tau_s = s.tim_tau_ref_s  #: last thermocouple time constant, s
        self.Q_im = 0.0  #: last intake volume flow at the sensor, m3/s
        self.Q_em = 0.0  #: last exhaust volume flow at the sensor, m3/s
        self._di = _DelayLine(p.X_Oc)
        self._de = _DelayLine(p.X_Oc)
        self._x = np.empty(12)
        self._h = -1.0
        self._set_h(h)

    def _set_h(self, h: float) -> None:
        s = self.s
        self._h = h
        p = self.p
        self._a = np.array((*(1.0 - math.exp(-h / tau) for tau in (
            s.map_tau_s, s.map_ecu_filter_s, s.maf_tau_s, s.o2_im_t63_s, s.o2_em_t63_s, s.pem_tau_s)),
            s.tim_tau_ref_s, s.tim_ref_flow_kg_s, s.tim_flow_exp, s.tim_tau_min_s, s.tim_tau_max_s,
            p.R_a, p.R_e / p.p_amb, s.o2_im_transport_m3, s.o2_em_transport_m3), dtype=float)

    def step(self, h: float, p_im: float, T_im: float, W_c: float, W_egr: float, W_ei: float, W_t: float,
             T_em: float, X_Oim: float, X_Oem: float, x_mz: float, T_cac: float, T_egr: float,
             p_em: float | None = None) -> None:
        """Air-path substep observer: advance every sensor by ``h`` seconds with the true values (SI);
        without ``p_em`` the exhaust pressure reading holds."""
        tr = np.array([[p_im, T_im, W_c, W_egr, W_ei, W_t, T_em, X_Oim, X_Oem, x_mz, T_cac, T_egr,
                        0.0 if p_em is None else p_em]])
        self.run(h, tr, p_em is not None)

    def run(self, h: float, trace: np.ndarray, with_pem: bool = True) -> None:
        """Air-path hook: :meth:`step` for every row of ``trace`` (columns
        :data:`~._air_kernels.TRACE_COLUMNS`), in order.

        MAP: element lag then the ECU filter; MAF lag; thermocouple lag with the flow-dependent time
        constant; UEGOs: transport line (volume flow x h per substep) then the cell lag; exhaust pressure lag.
        """
        if h != self._h:
            self._set_h(h)
        n = trace.shape[0]
        di, de, x = self._di, self._de, self._x
        di.room(n)
        de.room(n)
        x[:] = (self.map_sensor_Pa, self.map_Pa, self.maf_kg_s, self.tim_K, self.o2_im, self.o2_em,
                self.pem_Pa, self.tim_tau_s, self.Q_im, self.Q_em, di.V, de.V)
        sensor_substeps(h, trace, with_pem, self._a, x, di.vc, di.val, di.ix, de.vc, de.val, de.ix)
        (self.map_sensor_Pa, self.map_Pa, self.maf_kg_s, self.tim_K, self.o2_im, self.o2_em, self.pem_Pa,
         self.tim_tau_s, self.Q_im, self.Q_em, di.V, de.V) = x.tolist()

    def delays_s(self) -> tuple[float, float]:
        """Transport delays (intake UEGO, exhaust UEGO) at the last volume flows, s."""
        s = self.s
        return (s.o2_im_transport_m3 / self.Q_im if self.Q_im > 0.0 else math.inf,
                s.o2_em_transport_m3 / self.Q_em if self.Q_em > 0.0 else math.inf)
