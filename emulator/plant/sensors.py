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

from .config import AirPathParams, SensorParams


class _DelayLine:
    """Plug-flow transport: value history against cumulative volume; one monotonic reader."""

    __slots__ = ("vc", "val", "k", "V")

    def __init__(self, v0: float) -> None:
        self.vc = [-1e30, 0.0]
        self.val = [v0, v0]
        self.k = 0
        self.V = 0.0


class SensorModels:
    """Lagged, delayed sensor readings (true values in, unbiased readings out; SI units).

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
                 "Q_im", "Q_em", "pem_Pa", "_di", "_de", "_h", "_a")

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
        self._h = -1.0
        self._set_h(h)

    def _set_h(self, h: float) -> None:
        s = self.s
        self._h = h
        p = self.p
        self._a = (*(1.0 - math.exp(-h / tau) for tau in (s.map_tau_s, s.map_ecu_filter_s, s.maf_tau_s,
                                                           s.o2_im_t63_s, s.o2_em_t63_s, s.pem_tau_s)),
                   s.tim_tau_ref_s, s.tim_ref_flow_kg_s, s.tim_flow_exp, s.tim_tau_min_s, s.tim_tau_max_s,
                   p.R_a, p.R_e / p.p_amb, s.o2_im_transport_m3, s.o2_em_transport_m3)

    @staticmethod
    def _advance(d: _DelayLine, dV: float, v_s: float, value: float) -> float:
        """Append ``value`` after ``dV`` m3 of flow and return the value ``v_s`` m3 upstream in the flow."""
        V = d.V + dV
        d.V = V
        vc, val = d.vc, d.val
        vc.append(V)
        val.append(value)
        tgt = V - v_s
        k = d.k
        while vc[k + 1] < tgt:
            k += 1
        v0, v1 = vc[k], vc[k + 1]
        out = val[k] + (tgt - v0) / (v1 - v0) * (val[k + 1] - val[k]) if v1 > v0 and tgt > v0 else val[k]
        if k > 1024:
            del vc[:k], val[:k]
            k = 0
        d.k = k
        return out

    def step(self, h: float, p_im: float, T_im: float, W_c: float, W_egr: float, W_ei: float, W_t: float,
             T_em: float, X_Oim: float, X_Oem: float, x_mz: float, T_cac: float, T_egr: float,
             p_em: float | None = None) -> None:
        """Air-path substep observer: advance every sensor by ``h`` seconds with the true values (SI);
        without ``p_em`` the exhaust pressure reading holds."""
        if h != self._h:
            self._set_h(h)
        (a_map, a_ecu, a_maf, a_oi, a_oe, a_pem,
         tc_ref, tc_W, tc_exp, tc_lo, tc_hi, R_a, kQe, v_i, v_e) = self._a
        m = self.map_sensor_Pa + (p_im - self.map_sensor_Pa) * a_map
        self.map_sensor_Pa = m
        self.map_Pa += (m - self.map_Pa) * a_ecu
        self.maf_kg_s += (W_c - self.maf_kg_s) * a_maf
        if p_em is not None:
            self.pem_Pa += (p_em - self.pem_Pa) * a_pem
        tau = tc_ref * (tc_W / W_ei) ** tc_exp if W_ei > 1e-6 else tc_hi
        tau = tc_lo if tau < tc_lo else (tc_hi if tau > tc_hi else tau)
        self.tim_tau_s = tau
        x = h / tau  # <= h / tim_tau_min_s << 1: 1 - exp(-x) to O(x^3)
        self.tim_K += (T_im - self.tim_K) * (x - 0.5 * x * x)
        Q = W_ei * R_a * T_im / p_im
        self.Q_im = Q
        self.o2_im += (self._advance(self._di, Q * h, v_i, X_Oim) - self.o2_im) * a_oi
        Q = W_t * kQe * T_em
        self.Q_em = Q
        self.o2_em += (self._advance(self._de, Q * h, v_e, X_Oem) - self.o2_em) * a_oe

    def delays_s(self) -> tuple[float, float]:
        """Transport delays (intake UEGO, exhaust UEGO) at the last volume flows, s."""
        s = self.s
        return (s.o2_im_transport_m3 / self.Q_im if self.Q_im > 0.0 else math.inf,
                s.o2_em_transport_m3 / self.Q_em if self.Q_em > 0.0 else math.inf)
