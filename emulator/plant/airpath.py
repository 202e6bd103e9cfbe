"""Mean-value air path: Wahlstrom-Eriksson (2011) model with a charge-temperature model and its controller.

States: p_im, p_em (Pa), X_Oim, X_Oem (O2 mass fractions), w_t (turbo speed, rad/s), u_egr1, u_egr2, u_vgt
(actuator states, %), plus the Seliger one-step memory (T_1, x_r), the mixing-zone EGR fraction x_mz, and the
charge-temperature states (CAC core, EGR cooler core, coolant, coolant trim, manifold T_im). The O2 and
EGR fractions of the intake live in the mixing zone downstream of the EGR mixer (``mix_volume_m3``; the W-E
model lumps it into V_im, which stays the pressure volume). Actuator dead times (tau_degr, tau_dvgt) are
ring buffers of controller commands. Flows: compressor map, turbine with BSR efficiency, EGR valve with the
Psi_egr pressure-ratio function, cylinder flow with eta_vol; fuel from the requested (oxygen-based)
equivalence ratio and the cylinder air.

Integration: fixed substep ``substep_s`` (5 ms). Explicit Euler for p_im, X_Oim, x_mz, X_Oem, w_t and the
thermal states;
linearly-implicit Euler for p_em (the turbine-flow slope dW_t/dp_em is unbounded as p_em -> p_amb);
exact exponential discretisation of the linear actuator lags. The PI feedback of
:class:`~.airpath_control.AirPathController` is evaluated inline every substep. After every substep the
callables in ``substep_hooks`` (intake mixing, sensors) receive the new true values.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .airpath_control import (
    AirPathController,
    compressor_constants,
    compressor_map,
    cylinder_flow_constants,
    cylinder_inflow,
    f_vgt,
)
from .config import AirPathControl, AirPathParams, ChargeTemp
from .errors import PlantStateError


@dataclass
class AirPathOutputs:
    """Algebraic air-path signals of the last substep (SI units)."""

    W_c: float = 0.0  #: compressor (fresh air) mass flow, kg/s
    W_egr: float = 0.0  #: EGR mass flow, kg/s
    W_ei: float = 0.0  #: cylinder inflow, kg/s
    W_f: float = 0.0  #: fuel flow, kg/s
    W_t: float = 0.0  #: turbine mass flow, kg/s
    x_egr: float = 0.0  #: EGR mass fraction of the intake flow, -
    T_em: float = 298.0  #: exhaust manifold temperature, K
    T_e: float = 298.0  #: cylinder-out temperature, K
    x_r: float = 0.0  #: W-E residual gas fraction, -
    lambda_o: float = 100.0  #: oxygen-based air/fuel equivalence, -
    X_Oe: float = 0.2314  #: cylinder-out O2 mass fraction, -
    u_delta_mg: float = 0.0  #: fuel per cycle per cylinder, mg
    u_egr_pct: float = 0.0  #: EGR valve position, %
    u_vgt_pct: float = 100.0  #: VGT position, % open
    u_egr_cmd_pct: float = 0.0  #: EGR valve command (before the dead time), %
    u_vgt_cmd_pct: float = 100.0  #: VGT command (before the dead time), % open
    w_t: float = 5236.0  #: turbo speed, rad/s
    P_c: float = 0.0  #: compressor power, W
    P_t: float = 0.0  #: turbine power x mechanical efficiency, W


class AirPath:
    """Wahlstrom-Eriksson air-path state, integrator and closed-loop controller.

    Parameters
    ----------
    p : AirPathParams
        W-E parameters (with the emulator's documented scalings).
    ct : ChargeTemp
        Charge-temperature model constants.
    ctl : AirPathControl
        Controller gains and limits.
    n_cyl : int
        Number of cylinders.
    mix_volume_m3 : float, optional
        Volume of the well-mixed zone downstream of the EGR mixer that carries the intake O2 / EGR fraction
        dynamics, m3 (default: V_im, the W-E lumped manifold).
    compression_ratio : float
        Geometric compression ratio (Seliger cycle), -.

    Attributes set by the engine: ``n_e`` (rpm), ``phi`` (requested equivalence ratio), ``fuel_frac``
    (fraction of fuelled cylinders), ``boost_Pa``, ``egr_target`` (-), ``T_target`` (K). For open-loop
    studies set ``vgt_open_loop_pct`` / ``egr_open_loop_pct`` (actuator commands, %) and ``fuel_mg`` (fuel per
    cycle per cylinder, mg) instead of None. ``substep_hooks`` are called after every substep as
    ``f(h, p_im, T_im, W_c, W_egr, W_ei, W_t, T_em, X_Oim, X_Oem, x_mz, T_cac, T_egr, p_em)`` (SI units).
    """

    def __init__(self, p: AirPathParams, ct: ChargeTemp, ctl: AirPathControl, n_cyl: int,
                 mix_volume_m3: float | None = None, compression_ratio: float = 17.0) -> None:
        self.p, self.ct, self.ctl, self.n_cyl = p, ct, ctl, n_cyl
        self.V_mix = p.V_im if mix_volume_m3 is None else mix_volume_m3
        self.rc = compression_ratio  # geometry.compression_ratio (Engine); 17 = the W-E engine's
        self.controller = AirPathController(p, ctl, compression_ratio)
        h = p.substep_s
        self.h = h
        self.p_im = p.p_amb
        self.p_em = p.p_amb
        self.X_Oim = p.X_Oc
        self.X_Oem = p.X_Oc
        self.w_t = p.w_t_init_rad_s
        self.u_egr1 = 0.0
        self.u_egr2 = 0.0
        self.u_vgt = 100.0
        self.x_egr = 0.0
        self.x_mz = 0.0  #: EGR mass fraction of the mixing zone, -
        self.T_im = p.T_amb
        self.T_core = ct.coolant_K  #: CAC core temperature, K
        self.T_cool = ct.coolant_K  #: conditioned coolant temperature, K
        self.T_egr = ct.coolant_K  #: EGR cooler outlet temperature, K
        self.T_ecore = ct.coolant_K  #: EGR cooler core (tube wall) temperature, K
        self.T_cac = p.T_amb  #: CAC outlet temperature, K
        self.startup = False  #: boost loop in its start-up mode (switch-on until the target is first reached)
        self.substep_hooks: list[Callable[..., None]] = []
        self.T1 = p.T_amb
        self.trim_K = 0.0
        self.x_r = 0.0
        self.n_vdelay = max(1, round(p.tau_dvgt / h))
        self.n_edelay = max(1, round(p.tau_degr / h))
        self.buf_v = [100.0] * self.n_vdelay
        self.buf_e = [0.0] * self.n_edelay
        self.k_v = 0
        self.k_e = 0
        self.pending_s = 0.0
        self.out = AirPathOutputs(w_t=p.w_t_init_rad_s)
        self.n_e = 1200.0
        self.phi = 0.7
        self.fuel_frac = 1.0
        self.boost_Pa = p.p_amb
        self.egr_target = 0.0
        self.T_target = 300.0
        self.vgt_open_loop_pct: float | None = None
        self.egr_open_loop_pct: float | None = None
        self.fuel_mg: float | None = None
        self._const = self._constants()
        self._const2 = self._constants2()
        self._tgt_key: tuple[Any, ...] | None = None
        self._tgt: tuple[Any, ...] = ()

    def _constants(self) -> tuple[float, ...]:
        """Parameter-only constants of the substep loop (packed once)."""
        p, ct = self.p, self.ct
        h = self.h
        ga, ge = p.gamma_a, p.gamma_e
        rc = self.rc
        ce1, ce2, ce3 = p.c_egr
        m1, m2, m3 = p.c_m
        return (
            h, ga, 1.0 / ga, 1.0 - 1.0 / ga, 1.0 - 1.0 / ge, rc, rc ** (ga - 1.0), rc ** (1.0 - ga),
            p.R_a, p.R_e, p.c_pa, p.c_va, p.c_pe, p.p_amb, p.T_amb, p.X_Oc, p.AFs, p.q_HV, p.x_cv, p.eta_sc,
            p.T_w, p.h_tot * math.pi * p.d_pipe * p.l_pipe * p.n_pipe / p.c_pe,
            p.R_a / p.V_im, p.R_a / self.V_mix, p.R_e / p.V_em, 1.0 / p.J_t,
            p.A_egrmax * p.egr_area_scale, p.Pi_egropt, 1.0 / (1.0 - p.Pi_egropt), ce1, ce2, ce3,
            -ce2 / (2.0 * ce1),
            p.A_vgtmax * p.vgt_area_scale, p.K_t, p.R_t, p.BSR_opt, p.eta_tmmax, m1, m2, m3, p.w_tlin,
            p.c_mlin / (p.w_tlin - m2),
            compressor_constants(p),
            1.0 - math.exp(-h / p.tau_egr1), 1.0 - math.exp(-h / p.tau_egr2), p.K_egr,
            1.0 - math.exp(-h / p.tau_vgt), p.u_vgt_min_pct,
            1.0 - math.exp(-h / ct.manifold_tau_s), ct.cac_gas_eff, ct.cac_coolant_W_per_K,
            h / ct.cac_core_J_per_K, ct.egr_gas_eff, ct.egr_coolant_W_per_K, h / ct.egr_core_J_per_K,
            1.0 - math.exp(-h / ct.coolant_tau_s),
            ct.trim_kp, ct.trim_gain_per_s * h, ct.trim_limit_K,
        )

    def _constants2(self) -> tuple[Any, ...]:
        """Derived parameter constants of the loop (controller gains, filter factors, limits)."""
        p, c, ct = self.p, self.ctl, self.ct
        h = self.h
        ce1, ce2, ce3 = p.c_egr
        u_pk = -ce2 / (2.0 * ce1)
        ue_max = min(c.u_egr_max_pct, u_pk)

        def lag(tau: float) -> float:
            return 1.0 - math.exp(-h / tau) if tau > 0.0 else 1.0

        return (
            (1.0 - p.x_cv) / p.c_pa + p.x_cv / p.c_va, abs(p.x_cv) < 1e-9, p.K_egr - 1.0, p.AFs * p.X_Oc,
            p.c_f1, p.c_f2, p.c_vgt1, p.c_vgt2, 1.0 / p.c_vgt1, p.c_vol[0],
            lag(c.ff_filter_s), lag(c.boost_lag_s), lag(c.vgt_ff_lag_s),
            c.boost_kp, c.boost_ki_per_s * h, c.boost_int_limit_bar * 1e5, c.egr_kp, c.egr_ki_per_s * h,
            c.egr_int_limit, c.startup_boost_kp, c.startup_boost_ki_per_s * h,
            (f_vgt(p, 100.0) - p.c_f2) / p.c_f1, ce1 * ue_max * ue_max + ce2 * ue_max + ce3,
            ce2 * ce2 - 4.0 * ce1 * ce3, ue_max,
            ct.coolant_K - ct.trim_limit_K, ct.coolant_K + ct.trim_limit_K,
        )

    def _target_constants(self) -> tuple[Any, ...]:
        """Constants of the loop that change with the targets (speed, fuel, feedforward, Jacobian)."""
        p = self.p
        n_e = self.n_e
        if self.fuel_mg is None:
            phi_fuel, W_f_fix = self.phi * self.fuel_frac / (p.AFs * p.X_Oc), -1.0
        else:
            phi_fuel, W_f_fix = 0.0, 1e-6 * self.fuel_mg * n_e * self.n_cyl / 120.0
        p_tg = max(p.p_amb, self.boost_Pa)
        ol_v, ol_e = self.vgt_open_loop_pct, self.egr_open_loop_pct
        cn = self.controller
        if ol_v is None or ol_e is None:
            cn.update_feedforward(n_e, self.phi, p_tg, self.egr_target, self.T_target)
        return (n_e, cylinder_flow_constants(p, n_e), phi_fuel, W_f_fix, p_tg,
                self.egr_target, self.T_target, ol_v, ol_e, cn.ff_f_vgt, cn.ff_f_egr,
                cn.ff.p_em_Pa if cn.ff is not None else -1.0, *cn.J)

    def advance(self, dt_s: float) -> None:
        """Integrate by ``dt_s`` seconds (whole substeps; the remainder is carried to the next call)."""
        self.pending_s += dt_s
        n = int(self.pending_s / self.h + 1e-9)
        if n > 0:
            self.pending_s -= n * self.h
            self._run(n)

    def _run(self, n: int) -> None:
        """Integrate ``n`` substeps (tight scalar loop on locals)."""
        (h, ga, iga, kin, kin_e, rc, rc_g1, rc_1g,
         Ra, Re, cpa, cva, cpe, p_amb, T_amb, X_Oc, AFs, qHV, x_cv, eta_sc,
         T_w, pipe, kim, kmix, kem, iJ,
         A_egr, Piopt, iPiopt, ce1, ce2, ce3, u_pk,
         A_vgt, Kt, Rt, BSRopt, eta_tmax, m1, m2, m3, wtlin, cmlin,
         kc,
         ae1, ae2, Kegr, av, uvmin,
         aM, eff_g, UA, hiC, eff_ge, UAe, hiCe, a_cool, trim_kp, trim_g, trim_lim) = self._const
        (q_cv, cv_zero, Kegm1, AFX, cf1, cf2, cvg1, cvg2, icvg1, cv1, a_f, a_b, a_v,
         kp_b, ki_b, il_b, kp_x, ki_x, il_x, kp_s, ki_s, r_vmax, fe_max, ce_d, ue_max, T_cmin,
         T_cmax) = self._const2
        cn = self.controller
        sqrt, exp = math.sqrt, math.exp
        key = (self.n_e, self.phi, self.fuel_frac, self.fuel_mg, self.boost_Pa, self.egr_target,
               self.T_target, self.vgt_open_loop_pct, self.egr_open_loop_pct)
        if key != self._tgt_key:
            self._tgt_key = key
            self._tgt = self._target_constants()
        (n_e, kcyl, phi_fuel, W_f_fix, p_tg, x_tg, T_tg, ol_v, ol_e, ff_v, ff_e, pem_ff,
         Jvp, Jvx, Jep, Jex) = self._tgt
        hKt, bsr_max, cpaT = 0.5 * Kt, 2.0 * BSRopt, cpa * T_amb
        # loop invariants (exact: the same products, formed once)
        closed = ol_v is None or ol_e is None
        nce2, ce1x2, ce1x4 = -ce2, 2.0 * ce1, 4.0 * ce1
        effUA, effUAe, h_kmix, h_kim = eff_g * UA, eff_ge * UAe, h * kmix, h * kim
        pem_lim = pem_ff * self.ctl.pem_limit_ratio if pem_ff > 0.0 else 1e9
        if pem_ff > self.ctl.boost_sched_pr * p_tg:  # gain schedule: weaker boost loop near the turbine limit
            g_s = (self.ctl.boost_sched_pr * p_tg / pem_ff) ** self.ctl.boost_sched_exp
            kp_b, ki_b = kp_b * g_s, ki_b * g_s
        if cn.sp_boost_Pa < 0.0:
            # controller switched on with the first targets: the PI setpoints start at the targets, the
            # feedforward moves through its prefilters from the rest positions (VGT open, EGR valve shut)
            cn.sp_boost1_Pa = cn.sp_boost_Pa = p_tg
            cn.sp_egr = x_tg
            self.startup = ol_v is None or ol_e is None
        pf1, pf, xf, fvf, fef = cn.sp_boost1_Pa, cn.sp_boost_Pa, cn.sp_egr, cn.sp_f_vgt, cn.sp_f_egr
        fv1 = cn.sp_f_vgt1
        I_p, I_x = cn.i_boost_Pa, cn.i_egr
        buf_v, buf_e, nv, ne = self.buf_v, self.buf_e, self.n_vdelay, self.n_edelay
        k_v, k_e = self.k_v, self.k_e
        p_im, p_em, X_Oim, X_Oem, w_t = self.p_im, self.p_em, self.X_Oim, self.X_Oem, self.w_t
        u1, u2, uv = self.u_egr1, self.u_egr2, self.u_vgt
        T_im, T1, trim, x_r, x_egr = self.T_im, self.T1, self.trim_K, self.x_r, self.x_egr
        x_mz, T_core, T_cool, T_egr, T_cac = self.x_mz, self.T_core, self.T_cool, self.T_egr, self.T_cac
        T_ecore = self.T_ecore
        startup = self.startup
        hooks = self.substep_hooks
        uv_cmd = ue_cmd = 0.0
        W_c = W_egr = W_ei = W_f = W_t = T_em = T_e = X_Oe = P_c = P_t = 0.0
        for _ in range(n):
            # ---- controller (PI + feedforward, anti-windup) -> dead-time buffers ----
            pf1 += (p_tg - pf1) * a_f  # targets and feedforward move together through the prefilter ...
            fv1 += (ff_v - fv1) * a_f
            fvf += (fv1 - fvf) * a_v  # VGT feedforward lags the EGR one (slower EGR valve and EGR filling)
            xf += (x_tg - xf) * a_f
            fef += (ff_e - fef) * a_f
            pf += (pf1 - pf) * a_b  # ... and the boost setpoint also through the expected turbo lag
            if closed:
                # decoupled PI: the two loops produce target offsets (Pa, -) that the inverse Jacobian of the
                # static model maps to ln(turbine area) and EGR valve area changes
                e_p = pf - p_im
                e_x = xf - x_egr
                if startup and p_im >= p_tg:
                    startup = False  # boost reached the target once: normal gains from now on
                vp = (kp_s if startup else kp_b) * e_p + I_p
                vx = kp_x * e_x + I_x
                rv = (fvf * exp(Jvp * vp + Jvx * vx) - cf2) / cf1
                sv = 0
                if rv >= r_vmax:
                    uv_cmd, sv = 100.0, 1
                else:
                    uv_cmd = cvg2 - cvg1 * sqrt(1.0 - rv * rv) if rv > 0.0 else cvg2 - cvg1
                    if uv_cmd < uvmin:
                        uv_cmd, sv = uvmin, -1
                fe = fef + Jep * vp + Jex * vx
                se = 0
                if fe >= fe_max:
                    ue_cmd, se = ue_max, 1
                elif fe <= 0.0:
                    ue_cmd, se = 0.0, -1
                else:
                    ue_cmd = (nce2 + sqrt(ce_d + ce1x4 * fe)) / ce1x2
                    if ue_cmd > ue_max:
                        ue_cmd, se = ue_max, 1
                # conditional integration: an integrator stops when it pushes a saturated actuator further
                d = (ki_s if startup else ki_b) * e_p
                if p_em > pem_lim and d > 0.0:  # exhaust-pressure limiter: no further closing of the VGT
                    d = -ki_b * (p_em - pem_lim) * 0.1
                if not (sv * Jvp * d > 0.0 or se * Jep * d > 0.0):
                    I_p += d
                    I_p = il_b if I_p > il_b else (-il_b if I_p < -il_b else I_p)
                d = ki_x * e_x
                if not (sv * Jvx * d > 0.0 or se * Jex * d > 0.0):
                    I_x += d
                    I_x = il_x if I_x > il_x else (-il_x if I_x < -il_x else I_x)
                if ol_v is not None:
                    uv_cmd = ol_v
                if ol_e is not None:
                    ue_cmd = ol_e
            else:
                uv_cmd, ue_cmd = ol_v, ol_e
            ud = buf_v[k_v]
            buf_v[k_v] = uv_cmd
            k_v = k_v + 1 if k_v + 1 < nv else 0
            ed = buf_e[k_e]
            buf_e[k_e] = ue_cmd
            k_e = k_e + 1 if k_e + 1 < ne else 0
            # ---- actuators (exact first-order lags) ----
            u1 += (ed - u1) * ae1
            u2 += (ed - u2) * ae2
            uv += (ud - uv) * av
            ue = Kegr * u1 - Kegm1 * u2
            if ue < 0.0:
                ue = 0.0
            uvc = uv if uv > uvmin else uvmin
            # ---- cylinder flows and composition ----
            W_ei = cylinder_inflow(p_im, T_im, kcyl)
            W_f = phi_fuel * W_ei * X_Oim if W_f_fix < 0.0 else W_f_fix
            W_eo = W_f + W_ei
            X_Oe = (W_ei * X_Oim - W_f * AFX) / W_eo
            if X_Oe < 0.0:
                X_Oe = 0.0
            # ---- cylinder-out temperature, residual (Seliger, one-step memory of T_1 and x_r) ----
            Pi_e = p_em / p_im
            q_in = W_f * qHV * (1.0 - x_r) / W_eo
            Trc = T1 * rc_g1
            pe_i = Pi_e**iga
            if cv_zero:  # x_cv ~ 0 (W-E: 2.3e-14): x_p = 1
                x_v = 1.0 + q_in / (cpa * Trc)
                x_r = pe_i / (rc * x_v)
                T_e = eta_sc * (Pi_e / pe_i) * rc_1g * (q_in / cpa + Trc)
            else:
                x_p = 1.0 + q_in * x_cv / (cva * Trc)
                xpn = x_p ** (-iga)
                x_v = 1.0 + q_in * (1.0 - x_cv) / (cpa * (q_in * x_cv / cva + Trc))
                x_r = pe_i * xpn / (rc * x_v)
                T_e = eta_sc * (Pi_e / pe_i) * rc_1g / (x_p * xpn) * (q_in * q_cv + Trc)
            x_r = 1.0 if x_r > 1.0 else x_r
            T1 = x_r * T_e + (1.0 - x_r) * T_im
            if T1 < 273.0:
                T1 = 273.0
            T_em = T_w + (T_e - T_w) * exp(-pipe / W_eo)
            isq = 1.0 / sqrt(T_em * Re)
            # ---- EGR valve ----
            Pi_egr = p_im / p_em
            if Pi_egr >= 1.0:
                W_egr = 0.0
            else:
                s = (1.0 - (Pi_egr if Pi_egr > Piopt else Piopt)) * iPiopt - 1.0
                u = ue if ue < u_pk else u_pk
                W_egr = A_egr * (ce1 * u * u + ce2 * u + ce3) * (1.0 - s * s) * p_em * isq
            # ---- turbine ----
            Pi_t = p_amb / p_em
            if Pi_t > 0.9999:
                Pi_t = 0.9999
            PiK = Pi_t**Kt
            sqt = sqrt(1.0 - PiK)
            rv = (uvc - cvg2) * icvg1
            fv = cf2 + cf1 * sqrt(1.0 - rv * rv) if rv * rv < 1.0 else cf2
            if fv < 0.0:
                fv = 0.0
            kt = A_vgt * fv * isq
            W_t = kt * p_em * sqt
            dWt = kt * (sqt + hKt * PiK / sqt) if p_em * 0.9999 > p_amb else kt * sqt
            dh = cpe * T_em * (1.0 - Pi_t**kin_e)
            bsr = Rt * w_t / sqrt(dh + dh)
            if bsr > bsr_max:
                bsr = bsr_max
            c_m = m1 * (w_t - m2) ** m3 if w_t > wtlin else cmlin * (w_t - m2)
            bsr -= BSRopt
            eta_t = eta_tmax - c_m * bsr * bsr
            eta_t = 0.2 if eta_t < 0.2 else (1.0 if eta_t > 1.0 else eta_t)
            P_t = eta_t * W_t * dh
            # ---- compressor ----
            Pi_c = p_im / p_amb
            if Pi_c < 1.0:
                Pi_c = 1.0
            W_c, eta_c, pc = compressor_map(w_t, Pi_c, kc)
            P_c = W_c * cpaT * pc / eta_c
            x_egr = W_egr / (W_c + W_egr)
            # ---- charge temperature: CAC core + EGR cooler + manifold lags, conditioned coolant ----
            T_c = T_amb * (1.0 + pc / eta_c)  # compressor outlet
            wa, we = W_c * cpa, W_egr * cpe
            iw = 1.0 / (wa + we)
            G = eff_g * wa
            Ge = eff_ge * we
            eps_ss = effUA / (G + UA)  # steady CAC effectiveness toward the coolant
            eps_e = effUAe / (Ge + UAe)  # steady EGR cooler effectiveness toward the coolant
            B = (wa * eps_ss + we * eps_e) * iw  # steady T_mix = A + B T_cool (linear in the coolant)
            A = (wa * (1.0 - eps_ss) * T_c + we * (1.0 - eps_e) * T_em) * iw
            e_T = T_tg - T_im
            trim += trim_g * e_T
            trim = trim_lim if trim > trim_lim else (-trim_lim if trim < -trim_lim else trim)
            T_cmd = (T_tg - A) / B + trim_kp * e_T + trim  # coolant conditioning: static inverse + PI
            T_cmd = T_cmax if T_cmd > T_cmax else (T_cmin if T_cmd < T_cmin else T_cmd)
            T_cool += (T_cmd - T_cool) * a_cool
            T_core += (G * (T_c - T_core) - UA * (T_core - T_cool)) * hiC
            T_cac = T_c - eff_g * (T_c - T_core)
            T_ecore += (Ge * (T_em - T_ecore) - UAe * (T_ecore - T_cool)) * hiCe
            T_egr = T_em - eff_ge * (T_em - T_ecore)
            T_mix = (wa * T_cac + we * T_egr) * iw
            # ---- state update ----
            kT = h_kmix * T_im / p_im  # mixing zone downstream of the EGR mixer
            X_Oim += kT * ((X_Oem - X_Oim) * W_egr + (X_Oc - X_Oim) * W_c)
            x_mz += kT * ((1.0 - x_mz) * W_egr - x_mz * W_c)
            p_im += h_kim * T_im * (W_c + W_egr - W_ei)
            hkE = h * (kem * T_em)
            X_Oem += hkE / p_em * (X_Oe - X_Oem) * W_eo
            p_em += hkE * (W_eo - W_t - W_egr) / (1.0 + hkE * dWt)
            w_t += h * (P_t - P_c) * iJ / w_t
            if w_t < 500.0:
                w_t = 500.0
            T_im += (T_mix - T_im) * aM
            if p_em < p_amb:
                p_em = p_amb
            if p_im < 0.5 * p_amb:
                p_im = 0.5 * p_amb
            for f in hooks:
                f(h, p_im, T_im, W_c, W_egr, W_ei, W_t, T_em, X_Oim, X_Oem, x_mz, T_cac, T_egr, p_em)
        if not math.isfinite(p_im + p_em + w_t + X_Oim + X_Oem + T_im + T1 + x_r + I_p + I_x + x_mz + T_core):
            raise PlantStateError("air-path state became non-finite")
        cn.i_boost_Pa, cn.i_egr = I_p, I_x
        cn.sp_boost1_Pa, cn.sp_boost_Pa, cn.sp_egr, cn.sp_f_vgt, cn.sp_f_egr = pf1, pf, xf, fvf, fef
        cn.sp_f_vgt1 = fv1
        self.k_v, self.k_e = k_v, k_e
        self.p_im, self.p_em, self.X_Oim, self.X_Oem, self.w_t = p_im, p_em, X_Oim, X_Oem, w_t
        self.u_egr1, self.u_egr2, self.u_vgt = u1, u2, uv
        self.T_im, self.T1, self.trim_K, self.x_r, self.x_egr = T_im, T1, trim, x_r, x_egr
        self.x_mz, self.T_core, self.T_cool, self.T_egr, self.T_cac = x_mz, T_core, T_cool, T_egr, T_cac
        self.T_ecore = T_ecore
        self.startup = startup
        o = self.out
        o.W_c, o.W_egr, o.W_ei, o.W_f, o.W_t, o.x_egr = W_c, W_egr, W_ei, W_f, W_t, x_egr
        o.T_em, o.T_e, o.x_r, o.X_Oe, o.P_c, o.P_t, o.w_t = T_em, T_e, x_r, X_Oe, P_c, P_t, w_t
        # min(a, b) / max(a, b) as the same comparisons (b if b < a else a): no builtin calls
        v = W_f * AFs * X_Oc
        v = W_ei * X_Oim / (v if v > 1e-12 else 1e-12)
        o.lambda_o = v if v < 100.0 else 100.0
        o.u_delta_mg = W_f * 120.0 / (1e-6 * n_e * self.n_cyl)
        v = Kegr * u1 - (Kegr - 1.0) * u2
        v = v if v > 0.0 else 0.0
        o.u_egr_pct = v if v < 100.0 else 100.0
        v = uv if uv > uvmin else uvmin
        o.u_vgt_pct = v if v < 100.0 else 100.0
        o.u_egr_cmd_pct, o.u_vgt_cmd_pct = ue_cmd, uv_cmd

    def torque_Nm(self) -> float:
        """W-E brake torque, N m, at the current state (last substep's fuel and lambda)."""
        p = self.p
        u_delta_mg, lambda_o = self.out.u_delta_mg, self.out.lambda_o
        W_ig = (p.eta_igch * min(1.0, lambda_o) * (1.0 - self.rc ** (1.0 - p.gamma_cyl))
                * u_delta_mg * 1e-6 * p.q_HV * self.n_cyl)
        W_p = p.V_d * (self.p_em - self.p_im)
        nn = self.n_e * 1e-3
        f1, f2, f3 = p.c_fric
        W_fric = p.V_d * 1e5 * (f1 * nn * nn + f2 * nn + f3)
        return (W_ig - W_p - W_fric) / (4.0 * math.pi)

    def vgt_area(self) -> float:
        """Current W-E VGT effective-area function f_vgt (-), diagnostics."""
        return f_vgt(self.p, self.out.u_vgt_pct)
