"""Per-cylinder SOI control laws (adaptive, feedforward) and what every law shares.

All laws are pure, stateful objects: every input is passed in (no clock, no I/O), one call of
``command`` is one engine cycle of one cylinder. Units: crank angles in CAD aTDC (firing TDC = 0,
negative = before TDC), pressure in bar absolute, temperature in K, speed in rpm.

The laws return the *unlimited* SOI request; :class:`controller.limiter.SoiLimiter` applies the SOI
window and the per-cycle rate limit (the PID baseline is in :mod:`controller.pid`). The SOI actually
applied (after limiting) is what the caller feeds back as
``soi_prev_cad`` and inside :class:`Ca50Feedback`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from controller.model import (
    PAPER_GEOMETRY,
    X_R_MEAN,
    ControlModel,
    EngineGeometry,
    alpha,
    beta,
    egr_from_o2,
    model_states,
    soi_feedforward,
)

__all__ = [
    "AdaptiveLaw",
    "Ca50Feedback",
    "FeedforwardLaw",
    "FeedbackOnce",
    "Law",
    "Measurements",
]


#: Largest negative Eq. (1) EGR fraction that is taken as sensor noise around 0 (fraction).
EGR_SENSOR_TOLERANCE = 0.02


@dataclass(frozen=True)
class Measurements:
    """Engine-level measurements of one cycle (shared by all cylinders).

    Parameters
    ----------
    speed_rpm : float
        Engine speed in rpm.
    p_im_bar : float
        Intake manifold pressure in bar absolute.
    t_im_K : float
        Intake manifold temperature in K.
    x_o2_amb, x_o2_int, x_o2_exh : float
        O2 fractions (0..1) of ambient air, intake manifold and exhaust, for Eq. (1).
    phi : float
        Fuel equivalence ratio (-).
    p_em_bar, t_em_K : float or None
        Exhaust manifold pressure (bar absolute) and temperature (K), ``None`` when not received; only
        the hybrid law's residual estimate (:mod:`controller.residual`) reads them, and they are not
        part of :meth:`is_valid` (the paper's laws do not use them).
    """

    speed_rpm: float
    p_im_bar: float
    t_im_K: float
    x_o2_amb: float
    x_o2_int: float
    x_o2_exh: float
    phi: float
    p_em_bar: float | None = None
    t_em_K: float | None = None

    @property
    def egr(self) -> float:
        """EGR fraction (0..1) from Eq. (1); raises ValueError if not computable.

        Without EGR the intake O2 reads the ambient value, and sensor resolution or noise can put it
        a hair above: Eq. (1) values down to ``-EGR_SENSOR_TOLERANCE`` are read as 0, lower ones are
        kept (and make :meth:`is_valid` false)."""
        egr = egr_from_o2(self.x_o2_amb, self.x_o2_int, self.x_o2_exh)
        return 0.0 if -EGR_SENSOR_TOLERANCE <= egr < 0.0 else egr

    def is_valid(self) -> bool:
        """True if every value is finite and physical (positive speed, pressure, temperature, phi)
        and Eq. (1) gives an EGR fraction in [0, 1)."""
        values = (
            self.speed_rpm, self.p_im_bar, self.t_im_K, self.x_o2_amb, self.x_o2_int, self.x_o2_exh, self.phi,
        )  # fmt: skip
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            return False
        if min(self.speed_rpm, self.p_im_bar, self.t_im_K, self.phi) <= 0.0:
            return False
        try:
            egr = self.egr
        except ValueError:
            return False
        return 0.0 <= egr < 1.0


@dataclass(frozen=True)
class Ca50Feedback:
    """One CA50 measurement of a cylinder and the SOI that produced it.

    Parameters
    ----------
    ca50_cad : float
        Measured CA50 in CAD aTDC.
    soi_cad : float
        SOI actually applied (after limiting) in the measured cycle, CAD aTDC.
    cycle : int, optional
        Cycle counter of the measurement. When given, a law uses each sample once: a repeated
        ``cycle`` does not update the observer/integrator again. ``None`` means "new sample".
    """

    ca50_cad: float
    soi_cad: float
    cycle: int | None = None


class Law(Protocol):
    """Interface of a per-cylinder law (one call per engine cycle)."""

    def command(
        self,
        meas: Measurements,
        ca50_ref_cad: float,
        soi_prev_cad: float,
        feedback: Ca50Feedback | None = None,
    ) -> float:
        """Return the unlimited SOI request in CAD aTDC."""
        ...

    def reset(self, soi_cad: float | None = None) -> None:
        """Forget internal state (re-initialise on the next command)."""
        ...


class FeedbackOnce:
    """Remembers the last used ``Ca50Feedback.cycle`` so each sample is consumed once."""

    def __init__(self) -> None:
        self._last_cycle: int | None = None

    def fresh(self, feedback: Ca50Feedback | None) -> bool:
        if feedback is None:
            return False
        if feedback.cycle is not None:
            if feedback.cycle == self._last_cycle:
                return False
            self._last_cycle = feedback.cycle
        return True

    def clear(self) -> None:
        self._last_cycle = None


# --------------------------------------------------------------------------------------------- adaptive


class AdaptiveLaw:
    """Adaptive CA50 law with a gradient observer, Eqs. (20), (22), (32)-(33).

    Control, Eq. (20): ``u = y_d - alpha x1_hat - beta x2_hat`` with alpha, beta from the current
    measured speed and phi, Eqs. (17)-(18).

    Observer, Eqs. (32)-(33) with the gain ``g`` in place of the paper's 0.3::

        x1_hat += g alpha / (alpha^2 + beta^2) (y - ybar)
        x2_hat += g beta  / (alpha^2 + beta^2) (y - ybar)

    where ``y`` is the measured CA50 and ``ybar = u_applied + alpha x1_hat + beta x2_hat`` is the
    observed output of Eq. (22), computed with the SOI actually applied in the measured cycle. When
    that cycle's command was not limited, ``u_applied = y_d - alpha x1_hat - beta x2_hat`` and
    ``ybar = y_d`` (Eqs. (23)-(24)), i.e. exactly the paper's update. Under saturation or rate
    limiting the paper's ``y - y_d`` would blame the model for the limiter and wind the estimates
    up; ``y - ybar`` stays the model's prediction error, so the estimates remain correct.
    With constant states and no limiting, the tracking error contracts by ``(1 - g)`` per cycle and
    its square by ``(1 - g)^2`` (0.49 for g = 0.3, Appendix Eqs. (36)-(48)); 0 < g < 2 is required.

    The estimates are initialised from the model, Eqs. (15)-(16), at the measurements of the first
    command and the previous SOI; :meth:`reset` makes the next command re-initialise them.

    Parameters
    ----------
    model : ControlModel
        Coefficients.
    cylinder : int
        1..6.
    observer_gain : float
        Normalised observer gain g (paper: 0.3), 0 < g < 2.
    x_r_mean : float
        Residual fraction used to initialise x2 (paper mean 0.0642).
    geometry : EngineGeometry
        Cylinder geometry for V_SOI.
    """

    def __init__(
        self,
        model: ControlModel,
        cylinder: int,
        *,
        observer_gain: float = 0.3,
        x_r_mean: float = X_R_MEAN,
        geometry: EngineGeometry = PAPER_GEOMETRY,
    ) -> None:
        if not (0.0 < observer_gain < 2.0):
            raise ValueError(f"Expected 0 < observer_gain < 2, but got {observer_gain!r}")
        model.cylinder(cylinder)  # validates the cylinder number
        self.model = model
        self.cylinder = cylinder
        self.observer_gain = observer_gain
        self.x_r_mean = x_r_mean
        self.geometry = geometry
        self._x1_hat: float | None = None
        self._x2_hat: float | None = None
        self._once = FeedbackOnce()

    @property
    def x1_hat(self) -> float | None:
        """Estimated x1 (Eq. (15) state), ``None`` before the first command or after reset."""
        return self._x1_hat

    @property
    def x2_hat(self) -> float | None:
        """Estimated x2 (Eq. (16) state), ``None`` before the first command or after reset."""
        return self._x2_hat

    def reset(self, soi_cad: float | None = None) -> None:
        """Forget the estimates; the next command re-initialises them from the model.

        Parameters
        ----------
        soi_cad : float, optional
            Unused (interface compatibility with :class:`PidLaw`).
        """
        self._x1_hat = None
        self._x2_hat = None
        self._once.clear()

    def initialise(self, meas: Measurements, soi_cad: float) -> None:
        """Set the estimates to the model states, Eqs. (15)-(16), at ``meas`` and ``soi_cad`` (CAD aTDC)."""
        s = model_states(
            self.model, self.cylinder, soi_cad, speed_rpm=meas.speed_rpm, p_im_bar=meas.p_im_bar,
            t_im_K=meas.t_im_K, egr=meas.egr, phi=meas.phi, x_r=self.x_r_mean, geometry=self.geometry,
        )  # fmt: skip
        self._x1_hat = s.x1
        self._x2_hat = s.x2

    def command(
        self,
        meas: Measurements,
        ca50_ref_cad: float,
        soi_prev_cad: float,
        feedback: Ca50Feedback | None = None,
    ) -> float:
        """One cycle: initialise if needed, update the observer with ``feedback``, return Eq. (20).

        Parameters
        ----------
        meas : Measurements
            Current measurements (alpha, beta from speed and phi).
        ca50_ref_cad : float
            Desired CA50 y_d in CAD aTDC.
        soi_prev_cad : float
            Previous applied SOI of this cylinder, CAD aTDC (used only to initialise the estimates).
        feedback : Ca50Feedback, optional
            Last CA50 measurement and the SOI applied in that cycle; ``None`` = no new sample, the
            estimates are kept.

        Returns
        -------
        float
            Unlimited SOI request u in CAD aTDC.
        """
        if self._x1_hat is None or self._x2_hat is None:
            self.initialise(meas, soi_prev_cad)
        assert self._x1_hat is not None and self._x2_hat is not None
        a = alpha(meas.speed_rpm, meas.phi, self.model)  # Eq. (17)
        b = beta(meas.phi, self.model)  # Eq. (18)
        if self._once.fresh(feedback):
            assert feedback is not None
            ybar = feedback.soi_cad + a * self._x1_hat + b * self._x2_hat  # Eq. (22)
            err = feedback.ca50_cad - ybar
            k = self.observer_gain / (a * a + b * b)  # Eq. (31)
            self._x1_hat += k * a * err  # Eq. (32)
            self._x2_hat += k * b * err  # Eq. (33)
        return ca50_ref_cad - a * self._x1_hat - b * self._x2_hat  # Eq. (20)


# --------------------------------------------------------------------------------------------- feedforward


class FeedforwardLaw:
    """Open-loop model-based law, Eq. (35); needs no CA50 feedback.

    V_SOI is taken at the previous applied SOI and X_r at its mean (paper: 0.0642).

    Parameters
    ----------
    model : ControlModel
        Coefficients.
    cylinder : int
        1..6.
    x_r_mean : float
        Residual gas fraction (0..1).
    geometry : EngineGeometry
        Cylinder geometry.
    """

    def __init__(
        self,
        model: ControlModel,
        cylinder: int,
        *,
        x_r_mean: float = X_R_MEAN,
        geometry: EngineGeometry = PAPER_GEOMETRY,
    ) -> None:
        model.cylinder(cylinder)
        self.model = model
        self.cylinder = cylinder
        self.x_r_mean = x_r_mean
        self.geometry = geometry

    def reset(self, soi_cad: float | None = None) -> None:
        """No state; provided for the :class:`Law` interface."""

    def command(
        self,
        meas: Measurements,
        ca50_ref_cad: float,
        soi_prev_cad: float,
        feedback: Ca50Feedback | None = None,
    ) -> float:
        """Return the Eq. (35) SOI in CAD aTDC (``feedback`` is ignored)."""
        return soi_feedforward(
            self.model, self.cylinder, ca50_ref_cad, soi_prev_cad, speed_rpm=meas.speed_rpm,
            p_im_bar=meas.p_im_bar, t_im_K=meas.t_im_K, egr=meas.egr, phi=meas.phi, x_r=self.x_r_mean,
            geometry=self.geometry,
        )  # fmt: skip
