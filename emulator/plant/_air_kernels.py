"""Compiled (numba) scalar kernels of the air path: the substep loop and its substep observers.

The physics and the per-substep arithmetic are documented in :mod:`emulator.plant.airpath` (integrator and
inline PI controller), :mod:`emulator.plant.airpath_control` (compressor map, cylinder inflow),
:mod:`emulator.plant.sensors` (sensor lags and UEGO transport lines) and :mod:`emulator.plant.intake_mixing`
(transport history of the mixing zone); this module holds only the loops, on plain floats and float64 /
int64 arrays. Every operation is the one the Python code did, in the same order (no fastmath: no
reassociation, no fused multiply-add; ``math.exp``, ``log``, ``tanh``, ``**`` are libm's calls as in
CPython), so the results are bit-identical to the former Python loops.

Caching as in :mod:`emulator.plant._kernels` (``cache=True``, keyed by this file). numba does not invalidate
a cached kernel when a function it calls from *another* file changes, so every function the kernels call is
defined here (:func:`compressor_map`, :func:`cylinder_inflow`, :func:`amplitudes` are also what the Python
code calls: one implementation each).
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels import _jit

#: columns of the substep trace (one row per substep) that the air path hands to its observers
TRACE_COLUMNS = ("p_im", "T_im", "W_c", "W_egr", "W_ei", "W_t", "T_em", "X_Oim", "X_Oem", "x_mz", "T_cac",
                 "T_egr", "p_em")


@_jit
def compressor_map(w_t, Pi_c, k):
    """W-E compressor map: (mass flow kg/s, efficiency -, Pi_c^(1-1/gamma_a) - 1) at turbo speed ``w_t``
    (rad/s) and pressure ratio ``Pi_c`` (>= 1); ``k`` from ``airpath_control.compressor_constants`` (tuple
    or float64 array).

    One implementation for the air-path integrator and the static inverse.
    """
    kin, kPsi, a0, a1, a2, b0, b1, b2, kWc, Wcopt, picopt, cpi, eta_cmax, q11, q12x2, q22 = k
    pc = Pi_c**kin - 1.0
    psi = kPsi * pc / (w_t * w_t)
    arg = 1.0 - ((a0 * w_t + a1) * w_t + a2) * psi * psi
    W_c = kWc * w_t * math.sqrt(arg / ((b0 * w_t + b1) * w_t + b2)) if arg > 0.0 else 0.0
    if W_c < 1e-4:
        W_c = 1e-4
    x1 = W_c - Wcopt
    x2 = (Pi_c - 1.0) ** cpi - picopt
    eta_c = eta_cmax - (q11 * x1 * x1 + q12x2 * x1 * x2 + q22 * x2 * x2)
    return W_c, (0.2 if eta_c < 0.2 else eta_c), pc


@_jit
def cylinder_inflow(p_im, T_im, k):
    """W-E cylinder inflow W_ei = eta_vol p_im n_e V_d / (120 R_a T_im), kg/s, with
    eta_vol = c_vol1 sqrt(p_im) + c_vol2 sqrt(n_e) + c_vol3; ``k`` from ``cylinder_flow_constants``."""
    cv1, cv23, k_ei = k
    return (cv1 * math.sqrt(p_im) + cv23) * p_im * k_ei / T_im


@_jit
def air_substeps(n, c, c2, kc, tg, x, ik, buf_v, buf_e, tr, out):
    """Integrate ``n`` air-path substeps (``AirPath._run``); returns False if the state became non-finite.

    ``c``, ``c2``: the parameter constants (``AirPath._constants`` / ``_constants2``), ``kc`` the compressor
    map's; ``tg`` the target constants (``AirPath._target_constants``); ``x`` the float state (the order
    of the unpacking below, as ``AirPath._run`` packs it) and ``ik`` (k_v, k_e, startup), both updated in
    place (not when False is returned); ``buf_v``, ``buf_e`` the dead-time rings; ``tr`` (>= n, 13)
    receives one row per substep (:data:`TRACE_COLUMNS`); ``out`` the outputs of the last substep (W_c,
    W_egr, W_ei, W_f, W_t, T_em, T_e, X_Oe, P_c, P_t, lambda_o, u_delta_mg, u_egr_pct, u_vgt_pct and the
    EGR / VGT commands).
    """
    (h, ga, iga, kin, kin_e, rc, rc_g1, rc_1g,
     Ra, Re, cpa, cva, cpe, p_amb, T_amb, X_Oc, AFs, qHV, x_cv, eta_sc,
     T_w, pipe, kim, kmix, kem, iJ,
     A_egr, Piopt, iPiopt, ce1, ce2, ce3, u_pk,
     A_vgt, Kt, Rt, BSRopt, eta_tmax, m1, m2, m3, wtlin, cmlin,
     ae1, ae2, Kegr, av, uvmin,
     aM, eff_g, UA, hiC, eff_ge, UAe, hiCe, a_cool, trim_kp, trim_g, trim_lim) = c
    (q_cv, cv_zero_f, Kegm1, AFX, cf1, cf2, cvg1, cvg2, icvg1, cv1, a_f, a_b, a_v,
     kp_b0, ki_b0, il_b, kp_x, ki_x, il_x, kp_s, ki_s, r_vmax, fe_max, ce_d, ue_max, T_cmin, T_cmax) = c2
    (n_e, kcyl0, kcyl1, kcyl2, phi_fuel, W_f_fix, p_tg, x_tg, T_tg, ol_v, ol_e, ff_v, ff_e, pem_ff,
     Jvp, Jvx, Jep, Jex, has_ol_v, has_ol_e, kp_b, ki_b, pem_lim, n_cyl) = tg
    (p_im, p_em, X_Oim, X_Oem, w_t, u1, u2, uv, T_im, T1, trim, x_r, x_egr, x_mz, T_core, T_cool, T_egr,
     T_ecore, T_cac, I_p, I_x, pf1, pf, xf, fvf, fef, fv1) = x
    cv_zero = cv_zero_f != 0.0
    kcyl = (kcyl0, kcyl1, kcyl2)
    is_ol_v = has_ol_v != 0.0
    is_ol_e = has_ol_e != 0.0
    closed = not is_ol_v or not is_ol_e
    sqrt, exp = math.sqrt, math.exp
    k_v, k_e, startup = ik[0], ik[1], ik[2] != 0
    nv, ne = buf_v.size, buf_e.size
    hKt, bsr_max, cpaT = 0.5 * Kt, 2.0 * BSRopt, cpa * T_amb
    # loop invariants (exact: the same products, formed once)
    nce2, ce1x2, ce1x4 = -ce2, 2.0 * ce1, 4.0 * ce1
    effUA, effUAe, h_kmix, h_kim = eff_g * UA, eff_ge * UAe, h * kmix, h * kim
    uv_cmd = ue_cmd = 0.0
    W_c = W_egr = W_ei = W_f = W_t = T_em = T_e = X_Oe = P_c = P_t = 0.0
    for j in range(n):
        # ---- controller (PI + feedforward, anti-windup) -> dead-time buffers ----
        pf1 += (p_tg - pf1) * a_f  # targets and feedforward move together through the prefilter ...
        fv1 += (ff_v - fv1) * a_f
        fvf += (fv1 - fvf) * a_v  # VGT feedforward lags the EGR one (slower EGR valve and EGR filling)
        xf += (x_tg - xf) * a_f
        fef += (ff_e - fef) * a_f
        pf += (pf1 - pf) * a_b  # ... and the boost setpoint also through the expected turbo lag
        if closed:
            # decoupled PI: target offsets (Pa, -) mapped by the inverse Jacobian of the static model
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
            if is_ol_v:
                uv_cmd = ol_v
            if is_ol_e:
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
        r = tr[j]
        r[0], r[1], r[2], r[3], r[4], r[5], r[6] = p_im, T_im, W_c, W_egr, W_ei, W_t, T_em
        r[7], r[8], r[9], r[10], r[11], r[12] = X_Oim, X_Oem, x_mz, T_cac, T_egr, p_em
    if not math.isfinite(p_im + p_em + w_t + X_Oim + X_Oem + T_im + T1 + x_r + I_p + I_x + x_mz + T_core):
        return False
    x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8] = p_im, p_em, X_Oim, X_Oem, w_t, u1, u2, uv, T_im
    x[9], x[10], x[11], x[12], x[13], x[14], x[15], x[16] = T1, trim, x_r, x_egr, x_mz, T_core, T_cool, T_egr
    x[17], x[18], x[19], x[20], x[21], x[22], x[23] = T_ecore, T_cac, I_p, I_x, pf1, pf, xf
    x[24], x[25], x[26] = fvf, fef, fv1
    ik[0], ik[1], ik[2] = k_v, k_e, 1 if startup else 0
    # min(a, b) / max(a, b) as the same comparisons (b if b < a else a)
    v = W_f * AFs * X_Oc
    v = W_ei * X_Oim / (v if v > 1e-12 else 1e-12)
    lambda_o = v if v < 100.0 else 100.0
    u_delta_mg = W_f * 120.0 / (1e-6 * n_e * n_cyl)
    v = Kegr * u1 - (Kegr - 1.0) * u2
    v = v if v > 0.0 else 0.0
    u_egr_pct = v if v < 100.0 else 100.0
    v = uv if uv > uvmin else uvmin
    u_vgt_pct = v if v < 100.0 else 100.0
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = W_c, W_egr, W_ei, W_f, W_t, T_em, T_e
    out[7], out[8], out[9], out[10], out[11], out[12] = X_Oe, P_c, P_t, lambda_o, u_delta_mg, u_egr_pct
    out[13], out[14], out[15] = u_vgt_pct, ue_cmd, uv_cmd
    return True


# ---- substep observers: sensor lags and transport lines, intake-mixing history ----

@_jit
def _bisect_left(a, lo, hi, v):
    """``bisect.bisect_left`` on the entries ``a[lo:hi]`` (the same halving), as an index from ``lo``."""
    i, j = 0, hi - lo
    while i < j:
        mid = (i + j) // 2
        if a[lo + mid] < v:
            i = mid + 1
        else:
            j = mid
    return i


@_jit
def _delay_read(vc, val, ix, V, v_s, value):
    """Append ``value`` at cumulative volume ``V`` to a transport line and return the value ``v_s`` m3
    upstream in the flow (``ix`` = first entry, end, reader index from the first entry; updated)."""
    lo, hi, k = ix[0], ix[1], ix[2]
    vc[hi] = V
    val[hi] = value
    hi += 1
    tgt = V - v_s
    while k + 2 < hi - lo and vc[lo + k + 1] < tgt:
        k += 1
    i = lo + k
    v0, v1 = vc[i], vc[i + 1]
    out = val[i] + (tgt - v0) / (v1 - v0) * (val[i + 1] - val[i]) if v1 > v0 and tgt > v0 else val[i]
    if k > 1024:  # drop the entries behind the reader
        lo += k
        k = 0
    ix[0], ix[1], ix[2] = lo, hi, k
    return out


@_jit
def sensor_substeps(h, tr, with_pem, a, x, di_vc, di_val, di_ix, de_vc, de_val, de_ix):
    """Advance the sensors over the substeps ``tr`` (``SensorModels.step`` per row); ``a`` the constants
    (``SensorModels._set_h``), ``x`` the state (MAP element, MAP, MAF, thermocouple, UEGOs, exhaust
    pressure, thermocouple tau, volume flows, the lines' cumulative volumes; updated in place),
    ``di_*`` / ``de_*`` the intake / exhaust UEGO transport lines (room for ``len(tr)`` more entries)."""
    (a_map, a_ecu, a_maf, a_oi, a_oe, a_pem, tc_ref, tc_W, tc_exp, tc_lo, tc_hi, R_a, kQe, v_i, v_e) = a
    (map_s, map_f, maf, tim, o2i, o2e, pem, tau, Q_im, Q_em, V_i, V_e) = x
    for j in range(tr.shape[0]):
        r = tr[j]
        p_im, T_im, W_c, W_ei, W_t, T_em, X_Oim, X_Oem = r[0], r[1], r[2], r[4], r[5], r[6], r[7], r[8]
        m = map_s + (p_im - map_s) * a_map
        map_s = m
        map_f += (m - map_f) * a_ecu
        maf += (W_c - maf) * a_maf
        if with_pem:
            pem += (r[12] - pem) * a_pem
        tau = tc_ref * (tc_W / W_ei) ** tc_exp if W_ei > 1e-6 else tc_hi
        tau = tc_lo if tau < tc_lo else (tc_hi if tau > tc_hi else tau)
        xh = h / tau  # <= h / tim_tau_min_s << 1: 1 - exp(-x) to O(x^3)
        tim += (T_im - tim) * (xh - 0.5 * xh * xh)
        Q_im = W_ei * R_a * T_im / p_im
        V_i = V_i + Q_im * h
        o2i += (_delay_read(di_vc, di_val, di_ix, V_i, v_i, X_Oim) - o2i) * a_oi
        Q_em = W_t * kQe * T_em
        V_e = V_e + Q_em * h
        o2e += (_delay_read(de_vc, de_val, de_ix, V_e, v_e, X_Oem) - o2e) * a_oe
    x[0], x[1], x[2], x[3], x[4], x[5] = map_s, map_f, maf, tim, o2i, o2e
    x[6], x[7], x[8], x[9], x[10], x[11] = pem, tau, Q_im, Q_em, V_i, V_e


@_jit
def amplitudes(k, Q, W_c, W_egr, T_air, T_egr):
    """Maldistribution amplitudes (a_near, a_jet) with the constants ``k`` of ``IntakeMixing``:
    a_near = near_amp (Q_ref / Q)^k <= near_amp_max; a_jet = jet_amp tanh(ln(J/J_opt)/w), -jet_amp without
    EGR, +jet_amp (the J -> inf limit) for EGR into stalled fresh air (W_c <= 0: the compressor map gives
    W_c = 0 off its map)."""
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


@_jit
def mixing_substeps(h, tr, k, R_a, v_max, x, vc, hist, ix):
    """Extend the mixing-zone transport history over the substeps ``tr`` (``IntakeMixing.step`` per row);
    ``x`` = (V m3, Q m3/s) updated in place, ``vc`` / ``hist`` the history (room for ``len(tr)`` more
    entries), ``ix`` = (first entry, end), updated."""
    V, Q = x[0], x[1]
    lo, hi = ix[0], ix[1]
    for j in range(tr.shape[0]):
        r = tr[j]
        Q = r[4] * R_a * r[1] / r[0]
        V = V + Q * h
        a_near, a_jet = amplitudes(k, Q, r[2], r[3], r[10], r[11])
        vc[hi] = V
        hist[hi, 0], hist[hi, 1], hist[hi, 2] = r[9], a_near, a_jet
        hi += 1
        if hi - lo > 2048:
            cut = _bisect_left(vc, lo, hi, V - 1.5 * v_max) - 2
            if cut > 0:
                lo += cut
    x[0], x[1] = V, Q
    ix[0], ix[1] = lo, hi


@_jit
def history_read(vc, hist, ix, tgt):
    """(x, a_near, a_jet) of the mixing-zone history at cumulative volume ``tgt`` (``IntakeMixing._read``)."""
    lo, hi = ix[0], ix[1]
    k = _bisect_left(vc, lo, hi, tgt)
    if k >= hi - lo:
        k = hi - lo - 1
    if k == 0:
        return hist[lo, 0], hist[lo, 1], hist[lo, 2]
    i = lo + k
    v0, v1 = vc[i - 1], vc[i]
    f = (tgt - v0) / (v1 - v0) if v1 > v0 else 1.0
    x0, an0, aj0 = hist[i - 1, 0], hist[i - 1, 1], hist[i - 1, 2]
    x1, an1, aj1 = hist[i, 0], hist[i, 1], hist[i, 2]
    return x0 + f * (x1 - x0), an0 + f * (an1 - an0), aj0 + f * (aj1 - aj0)


def make_room(ix: np.ndarray, n: int, *bufs: np.ndarray) -> tuple[np.ndarray, ...]:
    """History buffers with room for ``n`` more entries: the live entries ``ix[0]:ix[1]`` moved to the
    front of new buffers (twice the need if the old size does not hold them); ``ix`` is updated."""
    lo, hi = int(ix[0]), int(ix[1])
    live = hi - lo
    cap = bufs[0].shape[0]
    if live + n > cap:
        cap = 2 * (live + n)
    out = []
    for b in bufs:
        nb = np.empty((cap, *b.shape[1:]))
        nb[:live] = b[lo:hi]
        out.append(nb)
    ix[0], ix[1] = 0, live
    return tuple(out)
