"""Mean-value air path: Wahlstrom-Eriksson (2011) algebraic relations under a shaped closed-loop response.

The boost pressure and EGR fraction follow their targets through second-order closed-loop responses tuned
to the paper (Fig. 11 boost overshoot/oscillation, Case 4 EGR 0 -> 50 % in ~0.7 s) with the W-E actuator dead
times. Everything else is the W-E model evaluated at those states: cylinder flow (volumetric efficiency), fuel
from the equivalence ratio, O2 mass fractions of both manifolds (W-E ODEs), Seliger cylinder-out temperature
and residual gas fraction, exhaust pipe loss, and the EGR-valve / VGT positions obtained by inverting the W-E
valve and turbine flow laws. A cooler model drives the intake temperature toward the target. Pure scalar
Python with a fixed explicit substep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import AirPathControl, AirPathParams, ChargeTemp
from .errors import PlantStateError


@dataclass
class AirPathOutputs:
    """Algebraic air-path signals of the last substep (SI units)."""

    W_c: float = 0.0  #: compressor (fresh air) mass flow, kg/s
    W_egr: float = 0.0  #: EGR mass flow, kg/s
    W_ei: float = 0.0  #: cylinder inflow, kg/s
    W_f: float = 0.0  #: fuel flow, kg/s
    x_egr: float = 0.0  #: EGR mass fraction of the intake flow, -
    T_em: float = 298.0  #: exhaust manifold temperature, K
    T_e: float = 298.0  #: cylinder-out temperature, K
    x_r: float = 0.0  #: W-E residual gas fraction, -
    lambda_o: float = 100.0  #: oxygen-based air/fuel equivalence, -
    X_Oe: float = 0.2314  #: cylinder-out O2 mass fraction, -
    u_delta_mg: float = 0.0  #: fuel per cycle per cylinder, mg
    u_egr_pct: float = 0.0  #: EGR valve position, %
    u_vgt_pct: float = 100.0  #: VGT position, % open
    w_t: float = 3000.0  #: turbo speed, rad/s


class AirPath:
    """Air-path state and integrator.

    Parameters
    ----------
    p : AirPathParams
        W-E parameters.
    ct : ChargeTemp
        Charge-temperature model constants.
    ctl : AirPathControl
        Closed-loop response shaping.
    n_cyl : int
        Number of cylinders.
    """

    def __init__(self, p: AirPathParams, ct: ChargeTemp, ctl: AirPathControl, n_cyl: int) -> None:
        self.p, self.ct, self.ctl, self.n_cyl = p, ct, ctl, n_cyl
        h = p.substep_s
        self.h = h
        self.p_im = p.p_amb
        self.dp_im = 0.0
        self.x_egr = 0.0
        self.dx_egr = 0.0
        self.X_Oim = p.X_Oc
        self.X_Oem = p.X_Oc
        self.T_im = p.T_amb
        self.T1 = p.T_amb
        self.trim_K = 0.0
        self.x_r = 0.0
        self.n_pdelay = max(1, round(p.tau_dvgt / h))
        self.n_edelay = max(1, round(p.tau_degr / h))
        self.buf_p = [p.p_amb] * self.n_pdelay
        self.buf_e = [0.0] * self.n_edelay
        self.k_idx = 0
        self.pending_s = 0.0
        self.out = AirPathOutputs(w_t=p.w_t_init_rad_s)
        self.n_e = 1200.0
        self.phi = 0.7
        self.fuel_frac = 1.0
        self.boost_Pa = p.p_amb
        self.egr_target = 0.0
        self.T_target = 300.0

    def advance(self, dt_s: float) -> None:
        """Integrate by ``dt_s`` seconds (whole substeps; the remainder is carried to the next call)."""
        self.pending_s += dt_s
        n = int(self.pending_s / self.h + 1e-9)
        if n > 0:
            self.pending_s -= n * self.h
            self._run(n)

    def _run(self, n: int) -> None:
        p, ct, ctl = self.p, self.ct, self.ctl
        h = self.h
        sqrt, exp = math.sqrt, math.exp
        ga = p.gamma_a
        Ra, cpa, cpe = p.R_a, p.c_pa, p.c_pe
        p_amb, T_amb, X_Oc, AFs, qHV = p.p_amb, p.T_amb, p.X_Oc, p.AFs, p.q_HV
        rc = 17.0
        rc_g1 = rc ** (ga - 1.0)
        rc_1g = rc ** (1.0 - ga)
        kin = 1.0 - 1.0 / ga
        cv1, cv2, cv3 = p.c_vol
        sq_ne = sqrt(self.n_e)
        k_ei = self.n_e * p.V_d / (120.0 * Ra)
        phi_fuel = self.phi * self.fuel_frac / (AFs * X_Oc)
        pipe = p.h_tot * math.pi * p.d_pipe * p.l_pipe * p.n_pipe / cpe
        a_T = 1.0 - exp(-h / ct.tau_s)
        kim = Ra / p.V_im
        wp2, zp2 = ctl.boost_wn_rad_s**2, 2.0 * ctl.boost_zeta * ctl.boost_wn_rad_s
        we2, ze2 = ctl.egr_wn_rad_s**2, 2.0 * ctl.egr_zeta * ctl.egr_wn_rad_s
        rate_max = ctl.boost_rate_max_bar_s * 1e5
        p_tg = max(p_amb, self.boost_Pa)
        e_tg = self.egr_target
        T_tg = self.T_target
        buf_p, buf_e, ndp, nde = self.buf_p, self.buf_e, self.n_pdelay, self.n_edelay
        k = self.k_idx
        p_im, dp, x_egr, dx = self.p_im, self.dp_im, self.x_egr, self.dx_egr
        X_Oim, X_Oem, T_im, T1, trim, x_r = self.X_Oim, self.X_Oem, self.T_im, self.T1, self.trim_K, self.x_r
        for _ in range(n):
            # ---- shaped closed loops (targets through the actuator dead times) ----
            pd = buf_p[k % ndp]
            buf_p[k % ndp] = p_tg
            ed = buf_e[k % nde]
            buf_e[k % nde] = e_tg
            k += 1
            dp += h * (wp2 * (pd - p_im) - zp2 * dp)
            dp = min(rate_max, max(-rate_max, dp))
            p_im = max(0.9 * p_amb, p_im + h * dp)
            dx += h * (we2 * (ed - x_egr) - ze2 * dx)
            x_egr = min(0.7, max(0.0, x_egr + h * dx))
            # ---- cylinder flows and composition (W-E) ----
            eta_vol = cv1 * sqrt(p_im) + cv2 * sq_ne + cv3
            W_ei = eta_vol * p_im * k_ei / T_im
            W_f = phi_fuel * W_ei * X_Oim
            W_eo = W_f + W_ei
            X_Oe = max(0.0, (W_ei * X_Oim - W_f * AFs * X_Oc) / W_eo)
            W_egr = x_egr * W_ei
            W_c = W_ei - W_egr
            # ---- cylinder-out temperature and residual (Seliger, x_cv ~ 0, one-step memory of T1) ----
            Pi_e = 1.0 + ctl.pem_ratio_base + ctl.pem_ratio_per_egr * x_egr + ctl.pem_ratio_per_bar * (
                p_im - p_amb
            ) * 1e-5
            q_in = W_f * qHV * (1.0 - x_r) / W_eo
            x_v = 1.0 + q_in / (cpa * T1 * rc_g1)
            x_r = min(1.0, max(0.0, Pi_e ** (1.0 / ga) / (rc * x_v)))
            T_e = p.eta_sc * Pi_e**kin * rc_1g * (q_in / cpa + T1 * rc_g1)
            T1 = max(273.0, x_r * T_e + (1.0 - x_r) * T_im)
            T_em = T_amb + (T_e - T_amb) * exp(-pipe / W_eo)
            # ---- charge temperature: intercooled air + cooled EGR, trimmed coolant ----
            Pi_c = max(1.0, p_im / p_amb)
            T_c = T_amb * (1.0 + (Pi_c**kin - 1.0) / p.eta_cmax)
            T_cool = ct.coolant_K + trim
            T_cac = T_c - ct.intercooler_eff * (T_c - T_cool)
            T_egrc = T_em - ct.egr_cooler_eff * (T_em - T_cool)
            wa, we = W_c * cpa, W_egr * cpe
            T_mix = (wa * T_cac + we * T_egrc) / (wa + we)
            trim = min(ct.trim_limit_K, max(-ct.trim_limit_K, trim + ct.trim_gain_per_s * (T_tg - T_im) * h))
            T_im += (T_mix - T_im) * a_T
            # ---- manifold O2 (W-E ODEs; the exhaust side is quasi-steady at its ~10 ms time constant) ----
            X_Oim += h * kim * T_im / p_im * ((X_Oem - X_Oim) * W_egr + (X_Oc - X_Oim) * W_c)
            X_Oim = min(X_Oc, max(0.0, X_Oim))
            X_Oem = X_Oe
        if not math.isfinite(p_im + dp + x_egr + dx + X_Oim + X_Oem + T_im + T1 + x_r):
            raise PlantStateError("air-path state became non-finite")
        self.k_idx = k % (ndp * nde)
        self.p_im, self.dp_im, self.x_egr, self.dx_egr = p_im, dp, x_egr, dx
        self.X_Oim, self.X_Oem, self.T_im, self.T1, self.trim_K, self.x_r = X_Oim, X_Oem, T_im, T1, trim, x_r
        o = self.out
        o.W_c, o.W_egr, o.W_ei, o.W_f, o.x_egr = W_c, W_egr, W_ei, W_f, x_egr
        o.T_em, o.T_e, o.x_r, o.X_Oe = T_em, T_e, x_r, X_Oe
        o.lambda_o = min(100.0, W_ei * X_Oim / max(1e-12, W_f * AFs * X_Oc))
        o.u_delta_mg = W_f * 120.0 / (1e-6 * self.n_e * self.n_cyl)
        self._actuators(p_im, Pi_e * p_im, W_egr, W_eo - W_egr, T_em)

    def _actuators(self, p_im: float, p_em: float, W_egr: float, W_t: float, T_em: float) -> None:
        """Invert the W-E EGR-valve, turbine and compressor laws for the positions and turbo speed."""
        p, o = self.p, self.out
        sq = math.sqrt(T_em * p.R_e)
        Pi_egr = min(1.0, max(p.Pi_egropt, p_im / p_em))
        s = (1.0 - Pi_egr) / (1.0 - p.Pi_egropt) - 1.0
        psi = max(1e-6, 1.0 - s * s)
        f_egr = W_egr * sq / (p.A_egrmax * p.egr_area_scale * psi * p_em)
        c1, c2, c3 = p.c_egr
        f_max = c3 - c2 * c2 / (4.0 * c1)
        if f_egr <= 0.0:
            o.u_egr_pct = 0.0
        elif f_egr >= f_max:
            o.u_egr_pct = 100.0
        else:
            o.u_egr_pct = (-c2 + math.sqrt(c2 * c2 - 4.0 * c1 * (c3 - f_egr))) / (2.0 * c1)
        Pi_t = min(p.p_amb / p_em, 0.9999)
        f_vgt = W_t * sq / (p.A_vgtmax * p.vgt_area_scale * p_em * math.sqrt(1.0 - Pi_t**p.K_t))
        r = min(1.0, max(0.0, (f_vgt - p.c_f2) / p.c_f1))
        o.u_vgt_pct = min(100.0, max(p.u_vgt_min_pct, p.c_vgt2 - p.c_vgt1 * math.sqrt(1.0 - r * r)))
        pk = max(1.0, p_im / p.p_amb) ** (1.0 - 1.0 / p.gamma_a) - 1.0
        o.w_t = max(p.w_t_init_rad_s, math.sqrt(2.0 * p.c_pa * p.T_amb * pk / p.psi_c_nominal) / p.R_c)
