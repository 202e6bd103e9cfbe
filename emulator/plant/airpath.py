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

The substep loop runs compiled (:func:`~._air_kernels.air_substeps`, numba) on the state packed into float64
arrays; this class keeps the state as attributes, packs the constants once (and the target constants when
the targets change) and unpacks the state after every call. Same operations in the same order as a Python
loop: bit-identical results.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._air_kernels import TRACE_COLUMNS, air_substeps
from .airpath_control import AirPathController, compressor_constants, cylinder_flow_constants, f_vgt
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
    cycle per cylinder, mg) instead of None. ``substep_hooks`` are called after the substeps of every
    :meth:`advance` as ``f(h, trace)``: ``trace`` a float64 array with one row per substep (in order) and
    the columns :data:`~._air_kernels.TRACE_COLUMNS` = p_im, T_im, W_c, W_egr, W_ei, W_t, T_em, X_Oim,
    X_Oem, x_mz, T_cac, T_egr, p_em (SI units), the true values at the end of that substep.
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
        self.buf_v = np.full(self.n_vdelay, 100.0)  #: VGT command dead-time ring, % open
        self.buf_e = np.zeros(self.n_edelay)  #: EGR valve command dead-time ring, %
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
        self._kc = np.array(compressor_constants(p))
        self._tgt_key: tuple[Any, ...] | None = None
        self._tgt = np.empty(0)
        self._p_tg = p.p_amb  #: boost target of the target constants, Pa
        self._x = np.empty(27)  #: packed float state (see _run)
        self._ik = np.zeros(3, dtype=np.int64)  #: packed k_v, k_e, startup
        self._trace = np.empty((8, len(TRACE_COLUMNS)))  #: substep rows for the hooks
        self._outv = np.empty(16)  #: packed outputs of the last substep

    def _constants(self) -> np.ndarray:
        """Parameter-only constants of the substep loop (packed once; the compressor map's apart)."""
        p, ct = self.p, self.ct
        h = self.h
        ga, ge = p.gamma_a, p.gamma_e
        rc = self.rc
        ce1, ce2, ce3 = p.c_egr
        m1, m2, m3 = p.c_m
        return np.array((
            h, ga, 1.0 / ga, 1.0 - 1.0 / ga, 1.0 - 1.0 / ge, rc, rc ** (ga - 1.0), rc ** (1.0 - ga),
            p.R_a, p.R_e, p.c_pa, p.c_va, p.c_pe, p.p_amb, p.T_amb, p.X_Oc, p.AFs, p.q_HV, p.x_cv, p.eta_sc,
            p.T_w, p.h_tot * math.pi * p.d_pipe * p.l_pipe * p.n_pipe / p.c_pe,
            p.R_a / p.V_im, p.R_a / self.V_mix, p.R_e / p.V_em, 1.0 / p.J_t,
            p.A_egrmax * p.egr_area_scale, p.Pi_egropt, 1.0 / (1.0 - p.Pi_egropt), ce1, ce2, ce3,
            -ce2 / (2.0 * ce1),
            p.A_vgtmax * p.vgt_area_scale, p.K_t, p.R_t, p.BSR_opt, p.eta_tmmax, m1, m2, m3, p.w_tlin,
            p.c_mlin / (p.w_tlin - m2),
            1.0 - math.exp(-h / p.tau_egr1), 1.0 - math.exp(-h / p.tau_egr2), p.K_egr,
            1.0 - math.exp(-h / p.tau_vgt), p.u_vgt_min_pct,
            1.0 - math.exp(-h / ct.manifold_tau_s), ct.cac_gas_eff, ct.cac_coolant_W_per_K,
            h / ct.cac_core_J_per_K, ct.egr_gas_eff, ct.egr_coolant_W_per_K, h / ct.egr_core_J_per_K,
            1.0 - math.exp(-h / ct.coolant_tau_s),
            ct.trim_kp, ct.trim_gain_per_s * h, ct.trim_limit_K,
        ), dtype=float)

    def _constants2(self) -> np.ndarray:
        """Derived parameter constants of the loop (controller gains, filter factors, limits; flags 0/1)."""
        p, c, ct = self.p, self.ctl, self.ct
        h = self.h
        ce1, ce2, ce3 = p.c_egr
        u_pk = -ce2 / (2.0 * ce1)
        ue_max = min(c.u_egr_max_pct, u_pk)

        def lag(tau: float) -> float:
            return 1.0 - math.exp(-h / tau) if tau > 0.0 else 1.0

        return np.array((
            (1.0 - p.x_cv) / p.c_pa + p.x_cv / p.c_va, abs(p.x_cv) < 1e-9, p.K_egr - 1.0, p.AFs * p.X_Oc,
            p.c_f1, p.c_f2, p.c_vgt1, p.c_vgt2, 1.0 / p.c_vgt1, p.c_vol[0],
            lag(c.ff_filter_s), lag(c.boost_lag_s), lag(c.vgt_ff_lag_s),
            c.boost_kp, c.boost_ki_per_s * h, c.boost_int_limit_bar * 1e5, c.egr_kp, c.egr_ki_per_s * h,
            c.egr_int_limit, c.startup_boost_kp, c.startup_boost_ki_per_s * h,
            (f_vgt(p, 100.0) - p.c_f2) / p.c_f1, ce1 * ue_max * ue_max + ce2 * ue_max + ce3,
            ce2 * ce2 - 4.0 * ce1 * ce3, ue_max,
            ct.coolant_K - ct.trim_limit_K, ct.coolant_K + ct.trim_limit_K,
        ), dtype=float)

    def _target_constants(self) -> np.ndarray:
        """Constants of the loop that change with the targets (speed, fuel, feedforward, Jacobian, the
        boost-loop gain schedule and exhaust-pressure limit; open-loop commands with 0/1 flags)."""
        p, c = self.p, self.ctl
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
        pem_ff = cn.ff.p_em_Pa if cn.ff is not None else -1.0
        kp_b, ki_b = c.boost_kp, c.boost_ki_per_s * self.h
        pem_lim = pem_ff * c.pem_limit_ratio if pem_ff > 0.0 else 1e9
        if pem_ff > c.boost_sched_pr * p_tg:  # gain schedule: weaker boost loop near the turbine limit
            g_s = (c.boost_sched_pr * p_tg / pem_ff) ** c.boost_sched_exp
            kp_b, ki_b = kp_b * g_s, ki_b * g_s
        self._p_tg = p_tg
        return np.array((n_e, *cylinder_flow_constants(p, n_e), phi_fuel, W_f_fix, p_tg,
                         self.egr_target, self.T_target, 0.0 if ol_v is None else ol_v,
                         0.0 if ol_e is None else ol_e, cn.ff_f_vgt, cn.ff_f_egr, pem_ff, *cn.J,
                         ol_v is not None, ol_e is not None, kp_b, ki_b, pem_lim, self.n_cyl), dtype=float)

    def advance(self, dt_s: float) -> None:
        """Integrate by ``dt_s`` seconds (whole substeps; the remainder is carried to the next call)."""
        self.pending_s += dt_s
        n = int(self.pending_s / self.h + 1e-9)
        if n > 0:
            self.pending_s -= n * self.h
            self._run(n)

    def _run(self, n: int) -> None:
        """Integrate ``n`` substeps (the compiled loop :func:`~._air_kernels.air_substeps` on the packed
        state), then hand the substeps to the hooks."""
        key = (self.n_e, self.phi, self.fuel_frac, self.fuel_mg, self.boost_Pa, self.egr_target,
               self.T_target, self.vgt_open_loop_pct, self.egr_open_loop_pct)
        if key != self._tgt_key:
            self._tgt_key = key
            self._tgt = self._target_constants()
        cn = self.controller
        if cn.sp_boost_Pa < 0.0:
            # controller switched on with the first targets: the PI setpoints start at the targets, the
            # feedforward moves through its prefilters from the rest positions (VGT open, EGR valve shut)
            cn.sp_boost1_Pa = cn.sp_boost_Pa = self._p_tg
            cn.sp_egr = self.egr_target
            self.startup = self.vgt_open_loop_pct is None or self.egr_open_loop_pct is None
        x, ik = self._x, self._ik
        x[:] = (self.p_im, self.p_em, self.X_Oim, self.X_Oem, self.w_t, self.u_egr1, self.u_egr2, self.u_vgt,
                self.T_im, self.T1, self.trim_K, self.x_r, self.x_egr, self.x_mz, self.T_core, self.T_cool,
                self.T_egr, self.T_ecore, self.T_cac, cn.i_boost_Pa, cn.i_egr, cn.sp_boost1_Pa,
                cn.sp_boost_Pa, cn.sp_egr, cn.sp_f_vgt, cn.sp_f_egr, cn.sp_f_vgt1)
        ik[:] = (self.k_v, self.k_e, self.startup)
        if n > self._trace.shape[0]:
            self._trace = np.empty((n, len(TRACE_COLUMNS)))
        tr = self._trace[:n]
        ok = air_substeps(n, self._const, self._const2, self._kc, self._tgt, x, ik, self.buf_v, self.buf_e,
                          tr, self._outv)
        for f in self.substep_hooks:
            f(self.h, tr)
        if not ok:
            raise PlantStateError("air-path state became non-finite")
        (self.p_im, self.p_em, self.X_Oim, self.X_Oem, self.w_t, self.u_egr1, self.u_egr2, self.u_vgt,
         self.T_im, self.T1, self.trim_K, self.x_r, self.x_egr, self.x_mz, self.T_core, self.T_cool,
         self.T_egr, self.T_ecore, self.T_cac, cn.i_boost_Pa, cn.i_egr, cn.sp_boost1_Pa,
         cn.sp_boost_Pa, cn.sp_egr, cn.sp_f_vgt, cn.sp_f_egr, cn.sp_f_vgt1) = x.tolist()
        self.k_v, self.k_e, startup = ik.tolist()
        self.startup = startup != 0
        o = self.out
        (o.W_c, o.W_egr, o.W_ei, o.W_f, o.W_t, o.T_em, o.T_e, o.X_Oe, o.P_c, o.P_t, o.lambda_o, o.u_delta_mg,
         o.u_egr_pct, o.u_vgt_pct, o.u_egr_cmd_pct, o.u_vgt_cmd_pct) = self._outv.tolist()
        o.x_egr, o.x_r, o.w_t = self.x_egr, self.x_r, self.w_t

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
