"""The hybrid law: the paper's feedforward model plus a per-cylinder Kalman observer of its CA50 error.

The paper's conclusion: feedforward (Eq. 35) moves SOI at once with the measured conditions but keeps
the model's error; the adaptive law (Eqs. 20, 32-33) removes the error but re-learns its states after
every change of operating point. The hybrid law keeps both parts:

**Model.** The CA50 the model predicts for SOI ``u`` at the measured conditions ``c`` (Eqs. 13-18,
with P_SOI, T_SOI at ``u`` itself) and the residual fraction of :mod:`controller.residual`::

    f(u, c) = u + alpha(c) x1(u, c) + beta(c) x2(c, X_r(c))

**Offset.** ``d`` (CAD, per cylinder) is the model's CA50 error *relative to the model at the current
conditions*: how much later than the reference the engine burns at the SOI the model asks for,
``d = y(u_ff) - CA50_ref`` with ``f(u_ff, c) = CA50_ref`` (Eq. 35 solved at the current conditions).
It is removed by moving SOI one-for-one, ``u = u_ff - d``. Why this form:

- *An additive offset in CA50, not in x1 or x2.* The calibrated model's residuals on this plant
  correlate with speed (a burn that takes a time, not an angle) and with injection timing, not with
  one state; an offset in x1 (ignition delay, scaled by alpha = N phi^-c12) or in x2 (scaled by
  beta) would extrapolate the error to a new point by a factor the residuals do not show (between
  Case 4's two points alpha grows by 19 % while the feedforward error changes sign). Everything the
  model does know about the conditions (speed, phi, EGR, P_IVC, T_IVC, X_r) moves SOI at once through
  ``u_ff``; ``d`` carries only what it does not know, so a change of operating point keeps the
  estimate instead of re-learning it.
- *Applied one-for-one in SOI.* The engine's dCA50/dSOI is 1.02-1.04 at the paper's points (the burn
  follows the injection), while the model's, 1 + d(alpha x1)/dSOI through P_SOI and T_SOI, is
  0.61-0.99 (0.61 at Case 4's 50 % EGR point). Correcting through the model (solving
  ``f(u) = CA50_ref - d``) would move SOI by ``d / 0.61`` there and make every correction overshoot by
  two thirds; with the unit gain of u in Eq. (14) the correction is what the engine needs.

**Control:** ``u_ff`` solves ``f(u_ff, c) = CA50_ref``: one Eq. (35) step from the previous SOI (the
paper's one-cycle approximation of V_SOI), then secant steps to the fixed point (``iterations`` model
evaluations in all); the command is ``u = u_ff - d``.

**Observer** (scalar Kalman filter on the random walk ``d_k+1 = d_k + w_k``), per fresh CA50 sample
``y`` of the cycle fired with the applied SOI ``u_a``, whose command had the feedforward SOI ``u_ff,a``
and the reference ``r_a``::

    sample      d_s = u_ff,a - u_a + (y - r_a)       (the engine's offset, unit SOI gain)
    innovation  nu = d_s - d,      S = P + R
    gain        K = P / S,   d += K nu,   P = (1 - K) P
    time update P += Q_k,    Q_k = q0 + (kappa |du_ff|)^2

Without limiting ``u_a = u_ff,a - d`` and ``nu`` is the CA50 error ``y - r_a``; under saturation or rate
limiting the sample uses the *applied* SOI (the engine's report), so the limiter never winds the
offset up.

- ``q0 = offset_walk_cad^2``: the offset's drift at a settled operating point (small: quiet steady state).
- ``kappa |du_ff|``: the operating point's own motion. ``du_ff`` is the change, since the last command, of
  the model's SOI for the reference (the feedforward command without ``d``); the model error can move
  with it by a share ``kappa`` (``motion_share``). The gain is therefore large during and right after
  any change of conditions or reference and falls back as soon as they stop moving — known at once,
  with no detection delay and no false alarms from CA50 noise.
- ``R``: measurement-noise variance from the *differences* of consecutive innovations,
  ``R += lambda (clip(((nu_k - nu_k-1)^2 - Q) / 2) - R)`` with ``lambda = 1 / noise_memory_cycles``:
  white noise gives E[(v_k - v_k-1)^2] / 2 = R, the random walk adds its own step variance Q (taken
  off), and an offset that drifts smoothly during a transient makes the innovations correlated (same
  sign, similar size) and hardly enters, so the drift does not pass for noise and lower the gain when
  it is needed most. Each sample is clipped to ``[noise_std_min^2, 9 R]``, and a sample the jump test
  flags (and the difference across it) is left out, so that a jump of the offset does not either.
- Jumps the conditions do not explain (a worn injector at start, a model error that changes at fixed
  measurements): when the sum of the last ``jump_window`` innovations exceeds ``jump_threshold``
  standard deviations of that sum, ``P`` is raised to the square of their mean (covariance matching),
  so the next gain is large.
- ``P`` starts at ``initial_std_cad^2`` (about the model's held-out CA50 error): the first sample
  corrects most of the model's error at once.

With constant conditions, an engine of unit SOI gain and no noise, the tracking error contracts by
``(1 - K_k)`` per sample (by ``(1 - g K_k)`` for an engine gain g; stable for 0 < g K < 2).

**Fallback.** The supervisor runs this law open-loop while CA50 is stale (Mode FF_FALLBACK): the
command keeps the last learned offset (it is relative to the model, so still the best estimate at new
conditions) and ``P`` keeps growing with ``Q_k``; :meth:`HybridLaw.reset` forgets only the pending
sample, not the offset.

The CTRL_STATUS states are reported in the adaptive law's coordinates: ``x1_hat`` the model's x1 at
``u_ff``, ``x2_hat = x2 + d / beta``, so that ``CA50_ref = u + alpha x1_hat + beta x2_hat``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from common.config import check, param

from .geometry import PAPER_GEOMETRY, EngineGeometry
from .laws import Ca50Feedback, FeedbackOnce, Measurements
from .model import X_R_MEAN, ControlModel, ModelStates, model_states
from .residual import EVC_CAD, RESIDUAL_TEMPERATURE_RATIO, residual_fraction

__all__ = ["HybridConfig", "HybridLaw"]


@dataclass(frozen=True)
class HybridConfig:
    """The hybrid law's observer and model settings (the controller file's ``hybrid:`` mapping).

    Parameters
    ----------
    initial_std_cad : float
        Prior standard deviation of the model's CA50 error, CAD (default 1.5: the calibrated model's
        held-out error std is 1.0-1.2 CAD, its max 2.5-4 CAD).
    offset_walk_cad : float
        Drift of the offset per cycle at a settled operating point, CAD (default 0.05: for seconds
        after a change the slow signals keep moving the model's inputs while the fast ones have
        settled — the intake thermocouple lags by 1-5 s, IC1's exhaust temperature comes every 500 ms,
        the walls warm over tens of cycles — which moves the offset by a few hundredths of a CAD per
        cycle; with 0.5 CAD CA50 noise it still gives a steady-state gain of about 0.1).
    motion_share : float
        Share of the model's own SOI move per cycle by which its error may move, -, ``kappa`` (default
        0.6: over the default model's 288-point calibration sweep the std of its CA50 error, 1.0 CAD,
        is 0.57 of the std of the SOI it asks for CA50 = 8 CAD, 1.8 CAD).
    noise_std_min_cad : float
        Floor of the measurement-noise estimate, CAD (default 0.05: the 0.01 CAD resolution of
        COMBUSTION.CA50 and the analyser's deterministic cycle-to-cycle spread).
    noise_std_init_cad : float
        Start value of the noise estimate, CAD (default 0.05, the floor: the first samples meet a large
        ``P`` anyway, and a noisy analyser raises ``R`` by up to 80 % per cycle, see ``noise_memory_cycles``).
    noise_memory_cycles : float
        Memory of the noise estimate, cycles (default 10, 0.8 s at 1500 rpm: after a transient has
        pumped ``R`` up, it is back within 1/e in 10 cycles; 10 samples give R within about +-45 %).
    jump_window : int
        Innovations summed by the jump test (default 3).
    jump_threshold : float
        Jump test threshold in standard deviations of that sum (default 4: one false alarm in about
        16 000 samples of Gaussian noise).
    iterations : int
        Model evaluations to solve Eq. (35) for V_SOI (default 3: the Eq. (35) step, then two secant
        steps, within 0.01 CAD after a 4 CAD SOI move; 1 = the paper's one-step approximation).
    dynamic_residual : bool
        Use the residual estimate of :mod:`controller.residual` when exhaust pressure and temperature
        are received (default true); else, and without them, X_r = ``x_r_mean``.
    residual_temperature_ratio : float
        T_r / T_em of the residual estimate (default 1.2).
    evc_cad : float
        Exhaust valve closing, CAD after the gas-exchange TDC (default 29, paper Table 1).
    """

    initial_std_cad: float = param(0.0, None, "CAD", lo_open=True, default=1.5)
    offset_walk_cad: float = param(0.0, None, "CAD", lo_open=True, default=0.05)
    motion_share: float = param(0.0, 2.0, default=0.6)
    noise_std_min_cad: float = param(0.0, None, "CAD", lo_open=True, default=0.05)
    noise_std_init_cad: float = param(0.0, None, "CAD", lo_open=True, default=0.05)
    noise_memory_cycles: float = param(1.0, None, "cycles", default=10.0)
    jump_window: int = param(1, 50, "cycles", default=3)
    jump_threshold: float = param(0.0, None, lo_open=True, default=4.0)
    iterations: int = param(1, 10, default=3)
    dynamic_residual: bool = True
    residual_temperature_ratio: float = param(0.5, 3.0, default=RESIDUAL_TEMPERATURE_RATIO)
    evc_cad: float = param(0.0, 90.0, "CAD", default=EVC_CAD)

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class _Command:
    """What a command was computed with: the model's feedforward SOI and the reference (CAD aTDC)."""

    soi_ff_cad: float
    ca50_ref_cad: float


class HybridLaw:
    """Feedforward model (Eq. 35) plus a Kalman observer of its CA50 offset (see module docstring).

    Parameters
    ----------
    model : ControlModel
        Coefficients.
    cylinder : int
        1..6.
    config : HybridConfig
        Observer and residual settings.
    x_r_mean : float
        Residual fraction when no dynamic estimate is available (paper 0.0642).
    geometry : EngineGeometry
        Cylinder geometry (V_IVC, V_SOI, V_EVC).
    """

    def __init__(
        self,
        model: ControlModel,
        cylinder: int,
        config: HybridConfig | None = None,
        *,
        x_r_mean: float = X_R_MEAN,
        geometry: EngineGeometry = PAPER_GEOMETRY,
    ) -> None:
        model.cylinder(cylinder)
        self.model = model
        self.cylinder = cylinder
        self.config = config if config is not None else HybridConfig()
        self.x_r_mean = x_r_mean
        self.geometry = geometry
        cfg = self.config
        self._d = 0.0
        self._p = cfg.initial_std_cad**2
        self._r = cfg.noise_std_init_cad**2
        self._u_ff_prev: float | None = None
        self._pending: _Command | None = None
        self._nu_prev: float | None = None
        self._q = cfg.offset_walk_cad**2  #: process noise of the last time update, CAD^2
        self._window: deque[tuple[float, float]] = deque(maxlen=cfg.jump_window)
        self._once = FeedbackOnce()
        self._states: ModelStates | None = None
        self.last_gain: float | None = None  #: Kalman gain of the last measurement update

    # -- state -----------------------------------------------------------------------------------
    @property
    def offset_cad(self) -> float:
        """Learned offset d: the engine's CA50 minus the reference at the model's feedforward SOI, CAD."""
        return self._d

    @property
    def offset_variance(self) -> float:
        """Variance P of the offset estimate, CAD^2."""
        return self._p

    @property
    def noise_variance(self) -> float:
        """Measurement-noise variance estimate R, CAD^2."""
        return self._r

    @property
    def x1_hat(self) -> float | None:
        """The model's x1 at the last command (Eq. 15), ``None`` before the first command."""
        return None if self._states is None else self._states.x1

    @property
    def x2_hat(self) -> float | None:
        """x2 of the last command plus the offset in x2 units, ``x2 + d / beta`` (``None`` before one)."""
        s = self._states
        return None if s is None else s.x2 + self._d / s.beta

    def reset(self, soi_cad: float | None = None) -> None:
        """Forget the pending sample and the jump window; keep the offset and its variance.

        Called by the supervisor when the law (re-)enters from another mode: the offset is relative to
        the model, so it is still the best estimate at whatever conditions the engine is at now.

        Parameters
        ----------
        soi_cad : float, optional
            Unused (interface compatibility).
        """
        self._pending = None
        self._nu_prev = None
        self._window.clear()
        self._once.clear()

    # -- model -----------------------------------------------------------------------------------
    def residual(self, meas: Measurements) -> float:
        """X_r for ``meas``: the dynamic estimate when enabled and the exhaust signals are present, else
        the mean."""
        cfg = self.config
        if not cfg.dynamic_residual or meas.p_em_bar is None or meas.t_em_K is None:
            return self.x_r_mean
        s = self._states_at(meas, -5.0, self.x_r_mean)  # P_IVC, T_IVC do not depend on SOI or X_r
        try:
            return residual_fraction(
                p_em_bar=meas.p_em_bar, t_em_K=meas.t_em_K, p_ivc_bar=s.p_ivc_bar, t_ivc_K=s.t_ivc_K,
                geometry=self.geometry, evc_cad=cfg.evc_cad, temperature_ratio=cfg.residual_temperature_ratio,
            )  # fmt: skip
        except ValueError:
            return self.x_r_mean

    def _states_at(self, meas: Measurements, soi_cad: float, x_r: float) -> ModelStates:
        return model_states(
            self.model, self.cylinder, soi_cad, speed_rpm=meas.speed_rpm, p_im_bar=meas.p_im_bar,
            t_im_K=meas.t_im_K, egr=meas.egr, phi=meas.phi, x_r=x_r, geometry=self.geometry,
        )  # fmt: skip

    def predict(self, soi_cad: float, meas: Measurements, x_r: float) -> float:
        """The model's CA50 ``f(u, c)`` (CAD aTDC) for SOI ``soi_cad`` at ``meas`` and ``x_r`` (no offset)."""
        s = self._states_at(meas, soi_cad, x_r)
        return soi_cad + s.alpha * s.x1 + s.beta * s.x2

    def _solve(self, target_cad: float, soi_start_cad: float, meas: Measurements, x_r: float) -> float:
        """SOI with ``f(SOI) = target``: the Eq. (35) step from ``soi_start_cad`` (a unit-slope Newton
        step, exactly the paper's one-step approximation), then secant steps on ``f`` (``f`` bends by
        about 0.2 CAD per CAD through P_SOI and T_SOI, so plain Eq. (35) iteration converges only by
        that factor per step; the secant converges superlinearly). ``iterations`` model evaluations."""
        u_prev, f_prev = soi_start_cad, None
        u = soi_start_cad
        for _ in range(self.config.iterations):
            s = self._states_at(meas, u, x_r)
            self._states = s
            f = u + s.alpha * s.x1 + s.beta * s.x2
            slope = 1.0 if f_prev is None or u == u_prev else (f - f_prev) / (u - u_prev)
            if not slope > 0.1:  # the model's dCA50/dSOI is near 1; a flat or inverted secant is noise
                slope = 1.0
            u_prev, f_prev = u, f
            u = u - (f - target_cad) / slope
            if abs(u - u_prev) < 1e-6:
                break
        return u

    # -- observer --------------------------------------------------------------------------------
    def _update(self, feedback: Ca50Feedback, now: _Command) -> None:
        """Measurement update with one fresh CA50 sample (module docstring, Observer); the sample is
        compared with the feedforward SOI and reference of its command, or with ``now`` when this law
        did not command that cycle (the first command, or after another mode)."""
        cmd = self._pending if self._pending is not None else now
        cfg = self.config
        d_sample = cmd.soi_ff_cad - feedback.soi_cad + (feedback.ca50_cad - cmd.ca50_ref_cad)
        nu = d_sample - self._d
        if not math.isfinite(nu):
            return
        p_prior = self._p
        self._window.append((nu, p_prior + self._r))
        total = sum(v for v, _ in self._window)
        total_var = sum(s for _, s in self._window)
        jump = total * total > cfg.jump_threshold**2 * total_var
        if jump:
            mean = total / len(self._window)
            self._p = max(self._p, mean * mean)
            self._window.clear()
        s = self._p + self._r
        k = self._p / s
        self._d += k * nu
        self._p = (1.0 - k) * self._p
        self.last_gain = k
        if self._nu_prev is not None and not jump:
            step = nu - self._nu_prev
            sample = min(max(0.5 * (step * step - self._q), cfg.noise_std_min_cad**2), 9.0 * self._r)
            self._r += (sample - self._r) / cfg.noise_memory_cycles
        self._nu_prev = None if jump else nu

    def command(
        self,
        meas: Measurements,
        ca50_ref_cad: float,
        soi_prev_cad: float,
        feedback: Ca50Feedback | None = None,
    ) -> float:
        """One cycle: measurement update with ``feedback``, time update, SOI for the reference.

        Parameters
        ----------
        meas : Measurements
            Current measurements.
        ca50_ref_cad : float
            CA50 reference, CAD aTDC.
        soi_prev_cad : float
            Previous applied SOI of this cylinder, CAD aTDC (start of the Eq. (35) iteration).
        feedback : Ca50Feedback, optional
            Last CA50 sample and the SOI applied in that cycle; ``None`` = no new sample (open loop).

        Returns
        -------
        float
            Unlimited SOI request in CAD aTDC.
        """
        x_r = self.residual(meas)
        u_ff = self._solve(ca50_ref_cad, soi_prev_cad + self._d, meas, x_r)
        now = _Command(u_ff, ca50_ref_cad)
        if self._once.fresh(feedback):
            assert feedback is not None
            self._update(feedback, now)
        u = u_ff - self._d
        motion = 0.0 if self._u_ff_prev is None else abs(u_ff - self._u_ff_prev)
        self._u_ff_prev = u_ff
        self._q = self.config.offset_walk_cad**2 + (self.config.motion_share * motion) ** 2
        self._p += self._q
        self._pending = now
        return u
