"""Air-path controller: static Wahlstrom-Eriksson feedforward plus PI feedback (VGT and EGR-valve loops).

Structure (the test cell's boost / EGR controller, paper Fig. 11 and Case 4):

- **Feedforward** ``u_ff = (u_vgt, u_egr)``: the static W-E model inverted at the targets. At steady state
  with imposed speed n_e, requested equivalence ratio phi, intake temperature T_im, boost target p_im and EGR
  target x_egr, every flow follows from p_im and x_egr (W_ei from eta_vol, W_c = (1 - x) W_ei,
  W_egr = x W_ei, fuel from phi); the turbo speed is the compressor-map speed that delivers W_c at p_im/p_amb
  (bisection), the exhaust pressure is the p_em at which turbine power equals compressor power (bisection,
  cylinder-out temperature by the Seliger fixed point), and the actuator positions follow by inverting the
  turbine flow law (VGT) and the EGR valve law (EGR valve). Solved when the targets change and cached.
- **Feedback**: decoupled PI. The boost error (Pa) and the EGR-fraction error drive two PI "target offsets"
  that the inverse Jacobian of the static model (finite differences of the inverse, cached with it) maps to
  ln(turbine area f_vgt) and EGR valve area f_egr, so each loop moves both actuators the way the static model
  says. Anti-windup: clamped integrators, conditional integration (an integrator stops when it pushes a
  saturated actuator further) and an exhaust-pressure limiter. 2-DOF prefilters shape target steps. The PI
  arithmetic runs inside the air-path integrator loop (``AirPath._run``) for speed; this module owns the
  integrator and prefilter states and the feedforward cache.

The compressor map and the cylinder inflow are compiled (defined in :mod:`._air_kernels`, one implementation
for the integrator and the static inverse) and re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._air_kernels import compressor_map, cylinder_inflow
from .config import AirPathControl, AirPathParams


@dataclass(frozen=True)
class SteadyPoint:
    """Static W-E solution at a target (SI units; ``reachable`` False if an actuator had to be clamped)."""

    u_vgt_pct: float  #: VGT position, % open
    u_egr_pct: float  #: EGR valve position, %
    p_em_Pa: float  #: exhaust manifold pressure, Pa
    w_t_rad_s: float  #: turbo speed, rad/s
    T_em_K: float  #: exhaust manifold temperature, K
    W_c: float  #: compressor flow, kg/s
    W_egr: float  #: EGR flow, kg/s
    W_f: float  #: fuel flow, kg/s
    reachable: bool


def compressor_constants(p: AirPathParams) -> tuple[float, ...]:
    """Constants of :func:`compressor_map` packed once from the W-E parameters."""
    a0, a1, a2 = p.c_wPsi
    b0, b1, b2 = p.c_wPhi
    q11, q12, _q21, q22 = p.Q_c
    return (1.0 - 1.0 / p.gamma_a, 2.0 * p.c_pa * p.T_amb / (p.R_c * p.R_c), a0, a1, a2, b0, b1, b2,
            p.p_amb * math.pi * p.R_c**3 / (p.R_a * p.T_amb), p.W_copt, p.pi_copt, p.c_pi, p.eta_cmax,
            q11, 2.0 * q12, q22)


def compressor(p: AirPathParams, w_t: float, Pi_c: float) -> tuple[float, float]:
    """W-E compressor map: mass flow (kg/s) and efficiency (-) at turbo speed ``w_t`` (rad/s), ratio Pi_c."""
    w_c, eta_c, _pc = compressor_map(w_t, Pi_c, compressor_constants(p))
    return w_c, eta_c


def cylinder_flow_constants(p: AirPathParams, n_e: float) -> tuple[float, float, float]:
    """Constants of :func:`cylinder_inflow` at engine speed ``n_e`` (rpm)."""
    cv1, cv2, cv3 = p.c_vol
    return cv1, cv2 * math.sqrt(n_e) + cv3, n_e * p.V_d / (120.0 * p.R_a)


def turbine_power(p: AirPathParams, w_t: float, p_em: float, T_em: float, W_t: float) -> float:
    """W-E turbine power times mechanical efficiency, W, for turbine flow ``W_t`` (kg/s)."""
    Pi_t = min(p.p_amb / p_em, 0.9999)
    dh = p.c_pe * T_em * (1.0 - Pi_t ** (1.0 - 1.0 / p.gamma_e))
    bsr = min(2.0 * p.BSR_opt, max(0.0, p.R_t * w_t / math.sqrt(2.0 * dh)))
    m1, m2, m3 = p.c_m
    c_m = m1 * (w_t - m2) ** m3 if w_t > p.w_tlin else p.c_mlin * (w_t - m2) / (p.w_tlin - m2)
    eta = min(1.0, max(0.2, p.eta_tmmax - c_m * (bsr - p.BSR_opt) ** 2))
    return eta * W_t * dh


def exhaust_temperature(p: AirPathParams, p_im: float, p_em: float, T_im: float, W_f: float, W_ei: float,
                        rc: float = 17.0) -> tuple[float, float, float]:
    """Seliger cycle with residual gas (fixed point) and pipe loss: (T_em K, T_e K, x_r -).

    ``rc`` is the geometric compression ratio (the engine passes geometry.compression_ratio).
    """
    ga = p.gamma_a
    rc_g1 = rc ** (ga - 1.0)
    W_eo = W_f + W_ei
    Pi_e = p_em / p_im
    x_r, T1, T_e = 0.0, T_im, T_im
    for _ in range(5):  # converges like x_r^k (x_r ~ 0.03)
        q_in = W_f * p.q_HV * (1.0 - x_r) / W_eo
        x_p = 1.0 + q_in * p.x_cv / (p.c_va * T1 * rc_g1)
        x_v = 1.0 + q_in * (1.0 - p.x_cv) / (p.c_pa * (q_in * p.x_cv / p.c_va + T1 * rc_g1))
        x_r = min(1.0, max(0.0, Pi_e ** (1.0 / ga) * x_p ** (-1.0 / ga) / (rc * x_v)))
        T_e = (p.eta_sc * Pi_e ** (1.0 - 1.0 / ga) * rc ** (1.0 - ga) * x_p ** (1.0 / ga - 1.0)
               * (q_in * ((1.0 - p.x_cv) / p.c_pa + p.x_cv / p.c_va) + T1 * rc_g1))
        T1 = max(273.0, x_r * T_e + (1.0 - x_r) * T_im)
    pipe = p.h_tot * math.pi * p.d_pipe * p.l_pipe * p.n_pipe / (W_eo * p.c_pe)
    return p.T_w + (T_e - p.T_w) * math.exp(-pipe), T_e, x_r


def f_vgt(p: AirPathParams, u_vgt: float) -> float:
    """W-E VGT effective-area function (-) at position ``u_vgt`` (% open)."""
    r = (u_vgt - p.c_vgt2) / p.c_vgt1
    return max(0.0, p.c_f2 + p.c_f1 * math.sqrt(max(0.0, 1.0 - r * r)))


def f_egr(p: AirPathParams, u_egr: float) -> float:
    """W-E EGR valve effective-area function (-) at position ``u_egr`` (%), flat beyond its peak."""
    c1, c2, c3 = p.c_egr
    u = min(u_egr, -c2 / (2.0 * c1))
    return c1 * u * u + c2 * u + c3


def steady_state_inverse(p: AirPathParams, n_e: float, phi: float, p_im: float, x_egr: float,
                         T_im: float, rc: float = 17.0) -> SteadyPoint:
    """Actuator positions giving boost ``p_im`` (Pa) and EGR fraction ``x_egr`` (-) at steady state.

    Parameters
    ----------
    p : AirPathParams
        W-E parameters (with the emulator's area scalings).
    n_e : float
        Engine speed, rpm.
    phi : float
        Oxygen-based equivalence ratio, -.
    p_im : float
        Intake manifold pressure target, Pa.
    x_egr : float
        EGR fraction target W_egr/(W_c + W_egr), -.
    T_im : float
        Intake manifold temperature, K.
    rc : float
        Geometric compression ratio, -.
    """
    W_ei = cylinder_inflow(p_im, T_im, cylinder_flow_constants(p, n_e))
    X_Oim = p.X_Oc
    W_f = 0.0
    for _ in range(40):  # composition fixed point, contraction factor x_egr (1 - phi) < 1
        W_f = phi * W_ei * X_Oim / (p.AFs * p.X_Oc)
        X_Oe = max(0.0, (W_ei * X_Oim - W_f * p.AFs * p.X_Oc) / (W_ei + W_f))
        X_Oim = x_egr * X_Oe + (1.0 - x_egr) * p.X_Oc
    W_c = (1.0 - x_egr) * W_ei
    W_egr = x_egr * W_ei
    W_t = W_ei + W_f - W_egr
    Pi_c = max(1.0, p_im / p.p_amb)
    # compressor speed for W_c at Pi_c (W_c rises with w_t; the map's c_Phi1 vanishes near 16.5e3 rad/s)
    lo, hi = 500.0, 15000.0
    kc = compressor_constants(p)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if compressor_map(mid, Pi_c, kc)[0] < W_c:
            lo = mid
        else:
            hi = mid
    w_t = 0.5 * (lo + hi)
    wc, eta_c, pc = compressor_map(w_t, Pi_c, kc)
    P_c = wc * p.c_pa * p.T_amb * pc / eta_c
    # exhaust pressure balancing turbine and compressor power: first crossing of a geometric scan (the
    # turbine power has a maximum in p_em because eta_tm falls at low blade-speed ratio), then bisection
    reachable = True
    lo = p.p_amb * 1.0002
    hi = lo
    best_p, best_P = lo, -1.0
    while True:
        hi = hi * 1.05
        P_t = turbine_power(p, w_t, hi, exhaust_temperature(p, p_im, hi, T_im, W_f, W_ei, rc)[0], W_t)
        if P_t >= P_c:
            break
        if P_t > best_P:
            best_p, best_P = hi, P_t
        if P_t < best_P or hi > 8.0e5:  # past the power maximum: not reachable
            lo = hi = best_p
            reachable = False
            break
        lo = hi
    for _ in range(32 if reachable else 0):
        mid = 0.5 * (lo + hi)
        T_em = exhaust_temperature(p, p_im, mid, T_im, W_f, W_ei, rc)[0]
        if turbine_power(p, w_t, mid, T_em, W_t) < P_c:
            lo = mid
        else:
            hi = mid
    p_em = 0.5 * (lo + hi)
    T_em = exhaust_temperature(p, p_im, p_em, T_im, W_f, W_ei, rc)[0]
    sq = math.sqrt(T_em * p.R_e)
    Pi_t = min(p.p_amb / p_em, 0.9999)
    fv = W_t * sq / (p.A_vgtmax * p.vgt_area_scale * p_em * math.sqrt(1.0 - Pi_t**p.K_t))
    r = (fv - p.c_f2) / p.c_f1
    if r >= 1.0 or fv > f_vgt(p, 100.0):
        u_vgt, reachable = 100.0, False
    else:
        u_vgt = p.c_vgt2 - p.c_vgt1 * math.sqrt(1.0 - max(0.0, r) ** 2)
        if u_vgt < p.u_vgt_min_pct:
            u_vgt, reachable = p.u_vgt_min_pct, False
    u_egr = 0.0
    if x_egr > 0.0:
        Pi_egr = min(1.0, max(p.Pi_egropt, p_im / p_em))
        s = (1.0 - Pi_egr) / (1.0 - p.Pi_egropt) - 1.0
        psi = 1.0 - s * s
        c1, c2, c3 = p.c_egr
        u_pk = -c2 / (2.0 * c1)
        fe_max = f_egr(p, u_pk)
        if psi <= 1e-9:
            u_egr, reachable = u_pk, False
        else:
            fe = W_egr * sq / (p.A_egrmax * p.egr_area_scale * psi * p_em)
            if fe >= fe_max:
                u_egr, reachable = u_pk, False
            else:
                u_egr = (-c2 + math.sqrt(c2 * c2 - 4.0 * c1 * (c3 - fe))) / (2.0 * c1)
    return SteadyPoint(u_vgt, u_egr, p_em, w_t, T_em, W_c, W_egr, W_f, reachable)


class AirPathController:
    """Feedforward cache, PI gains and integrator states of the VGT and EGR-valve loops.

    Parameters
    ----------
    p : AirPathParams
        W-E parameters used by the feedforward solve.
    c : AirPathControl
        Gains and limits.
    rc : float
        Geometric compression ratio, -.
    """

    def __init__(self, p: AirPathParams, c: AirPathControl, rc: float = 17.0) -> None:
        self.p, self.c, self.rc = p, c, rc
        self.i_boost_Pa = 0.0  #: boost-loop integrator (boost target offset), Pa
        self.i_egr = 0.0  #: EGR-loop integrator (EGR-fraction target offset), -
        #: inverse Jacobian of the static model at the targets: d ln f_vgt/dp_im (1/Pa), d ln f_vgt/dx_egr,
        #: d f_egr/dp_im (1/Pa), d f_egr/dx_egr
        self.J: tuple[float, float, float, float] = (-1.0 / 3e5, 0.0, 0.0, 1.0)
        self.ff_vgt_pct = 100.0  #: feedforward VGT position at the targets, % open
        self.ff_egr_pct = 0.0  #: feedforward EGR valve position at the targets, %
        self.ff_f_vgt = f_vgt(p, 100.0)  #: feedforward VGT area function f_vgt, -
        self.ff_f_egr = 0.0  #: feedforward EGR valve area function f_egr, -
        self.sp_boost1_Pa = -1.0  #: boost target after the feedforward prefilter, Pa
        self.sp_boost_Pa = -1.0  #: PI boost setpoint (after the turbo-lag model), Pa (< 0: unset)
        self.sp_egr = 0.0  #: prefiltered EGR-fraction setpoint, -
        self.sp_f_vgt1 = self.ff_f_vgt  #: VGT feedforward area after the common prefilter, -
        self.sp_f_vgt = self.ff_f_vgt  #: VGT feedforward area after the extra VGT lag, -
        self.sp_f_egr = 0.0  #: prefiltered EGR feedforward area, -
        self.ff: SteadyPoint | None = None
        self._key: tuple[float, ...] | None = None
        self._cache: dict[tuple[float, ...], tuple[SteadyPoint, tuple[float, float, float, float]]] = {}

    def _solve(self, key: tuple[float, ...]) -> tuple[SteadyPoint, tuple[float, float, float, float]]:
        """Static inverse and its Jacobian at ``key`` = (rpm, phi, Pa, EGR fraction, K), cached."""
        hit = self._cache.get(key)
        if hit is None:
            n, phi_k, p_k, x_k, T_k = key
            sp = steady_state_inverse(self.p, n, phi_k, p_k, x_k, T_k, self.rc)
            dp = 0.05e5 if p_k < 2.9e5 else -0.05e5
            dx = 0.02 if x_k < 0.55 else -0.02
            s_p = steady_state_inverse(self.p, n, phi_k, p_k + dp, x_k, T_k, self.rc)
            s_x = steady_state_inverse(self.p, n, phi_k, p_k, x_k + dx, T_k, self.rc)
            fv0 = math.log(max(1e-3, f_vgt(self.p, sp.u_vgt_pct)))
            fe0 = f_egr(self.p, sp.u_egr_pct)
            jvp = (math.log(max(1e-3, f_vgt(self.p, s_p.u_vgt_pct))) - fv0) / dp
            jvx = (math.log(max(1e-3, f_vgt(self.p, s_x.u_vgt_pct))) - fv0) / dx
            jep = (f_egr(self.p, s_p.u_egr_pct) - fe0) / dp
            jex = (f_egr(self.p, s_x.u_egr_pct) - fe0) / dx
            if not jvp < -1e-7:  # saturated neighbour: fall back to the typical sensitivities
                jvp = -1.0 / 3e5
            if not jex > 0.05:
                jex = 1.0
            hit = (sp, (jvp, jvx, jep, jex))
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def update_feedforward(self, n_e: float, phi: float, p_im: float, x_egr: float, T_im: float) -> None:
        """Solve (or fetch from the cache) the static inverse at these targets (rpm, -, Pa, -, K).

        Changes of speed, phi or T_im pass to the feedforward at once (the prefilter states are shifted by
        the change they cause); changes of the boost / EGR targets go through the prefilters.
        """
        key = (round(n_e, 1), round(phi, 4), round(p_im, -1), round(x_egr, 4), round(T_im, 1))
        if key == self._key:
            return
        old = self._key
        sp, self.J = self._solve(key)
        f_v = f_vgt(self.p, sp.u_vgt_pct)
        f_e = f_egr(self.p, min(self.c.u_egr_max_pct, sp.u_egr_pct))
        moved = old is not None and (key[0], key[1], key[4]) != (old[0], old[1], old[4])
        if moved and old is not None and self.sp_boost_Pa >= 0.0:
            if key[2:4] == old[2:4]:
                f_v0, f_e0 = f_v, f_e
            else:  # targets changed as well: only the operating-point part of the change passes at once
                sp0 = self._solve((key[0], key[1], old[2], old[3], key[4]))[0]
                f_v0 = f_vgt(self.p, sp0.u_vgt_pct)
                f_e0 = f_egr(self.p, min(self.c.u_egr_max_pct, sp0.u_egr_pct))
            r = f_v0 / max(1e-6, self.ff_f_vgt)
            self.sp_f_vgt1 *= r
            self.sp_f_vgt *= r
            self.sp_f_egr = max(0.0, self.sp_f_egr + f_e0 - self.ff_f_egr)
        self._key, self.ff = key, sp
        self.ff_vgt_pct = sp.u_vgt_pct
        self.ff_egr_pct = min(self.c.u_egr_max_pct, sp.u_egr_pct)
        self.ff_f_vgt, self.ff_f_egr = f_v, f_e
