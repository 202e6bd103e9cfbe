"""The paper's baseline: a per-cylinder discrete PID on the CA50 error, with anti-windup.

Pure and stateful like the other laws (:mod:`controller.laws`): one call of ``command`` is one
engine cycle of one cylinder; crank angles in CAD aTDC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from common.config import check, param
from controller.laws import Ca50Feedback, FeedbackOnce, Measurements

__all__ = ["PidGains", "PidLaw"]


@dataclass(frozen=True)
class PidGains:
    """Discrete per-cycle PID gains on the CA50 error ``e = CA50_ref - CA50`` (CAD).

    Output ``SOI = base + kp e + I + D``, ``I += ki e`` per cycle, ``D = -kd (CA50_k - CA50_k-1)``
    (derivative on measurement, no kick on reference steps).

    The defaults (kp 0.05, ki 0.1, kd 0) are deliberately slow, like the paper's baseline PID. On a
    plant ``CA50 = g SOI + d`` with a one-cycle measurement delay the closed-loop error obeys
    ``e_k+1 = (1 - g kp - g ki) e_k + g kp e_k-1``: the dominant pole is 0.905 for g = 1 and 0.923 for
    g = 0.8, i.e. a 2 % settling time of about 39-49 cycles, and the loop stays stable for g up to ~5.

    Parameters
    ----------
    kp : float
        Proportional gain, CAD SOI per CAD CA50 error.
    ki : float
        Integral gain per cycle, CAD SOI per CAD error per cycle.
    kd : float
        Derivative gain, CAD SOI per CAD CA50 change per cycle.
    """

    kp: float = param(0.0, 10.0, "CAD/CAD", default=0.05)
    ki: float = param(0.0, 10.0, "CAD/CAD/cycle", default=0.1)
    kd: float = param(0.0, 10.0, "CAD/(CAD/cycle)", default=0.0)

    def __post_init__(self) -> None:
        check(self)


class PidLaw:
    """Per-cylinder discrete PID on the CA50 error (the paper's baseline), with anti-windup.

    Anti-windup is conditional integration against the SOI window: the integrator does not take a
    step that would push an output already beyond the window further out, and ``base + I`` is
    clamped to the window. Without a new CA50 sample the last output is held.

    Parameters
    ----------
    gains : PidGains
        Gains (defaults documented in :class:`PidGains`).
    base_soi_cad : float
        Starting/base SOI in CAD aTDC (output with zero error and zero integrator).
    soi_min_cad, soi_max_cad : float
        SOI window used for anti-windup, CAD aTDC.
    """

    def __init__(
        self,
        gains: PidGains | None = None,
        *,
        base_soi_cad: float = -6.0,
        soi_min_cad: float = -12.0,
        soi_max_cad: float = 2.0,
    ) -> None:
        if not soi_min_cad < soi_max_cad:
            raise ValueError(f"Expected soi_min_cad < soi_max_cad, but got {soi_min_cad!r}, {soi_max_cad!r}")
        self.gains = gains if gains is not None else PidGains()
        self.base_soi_cad = base_soi_cad
        self.soi_min_cad = soi_min_cad
        self.soi_max_cad = soi_max_cad
        self._integrator_cad = 0.0
        self._last_ca50: float | None = None
        self._last_output: float | None = None
        self._once = FeedbackOnce()

    @property
    def integrator_cad(self) -> float:
        """Integrator state I in CAD SOI."""
        return self._integrator_cad

    def reset(self, soi_cad: float | None = None) -> None:
        """Reset for a (bumpless) start.

        Parameters
        ----------
        soi_cad : float, optional
            SOI (CAD aTDC) the output should continue from: ``I = clip(soi) - base``. ``None``
            resets the integrator to zero (output starts at ``base_soi_cad``).
        """
        if soi_cad is None or not math.isfinite(soi_cad):
            self._integrator_cad = 0.0
        else:
            self._integrator_cad = min(max(soi_cad, self.soi_min_cad), self.soi_max_cad) - self.base_soi_cad
        self._last_ca50 = None
        self._last_output = None
        self._once.clear()

    def command(
        self,
        meas: Measurements,
        ca50_ref_cad: float,
        soi_prev_cad: float,
        feedback: Ca50Feedback | None = None,
    ) -> float:
        """One cycle of the PID.

        Parameters
        ----------
        meas : Measurements
            Unused by the PID (interface compatibility).
        ca50_ref_cad : float
            CA50 reference in CAD aTDC.
        soi_prev_cad : float
            Unused (the PID works from its own integrator); kept for the interface.
        feedback : Ca50Feedback, optional
            Last CA50 measurement; ``None`` (or a repeated cycle) holds the last output.

        Returns
        -------
        float
            Unlimited SOI request in CAD aTDC.
        """
        if not self._once.fresh(feedback):
            if self._last_output is None:
                return self.base_soi_cad + self._integrator_cad
            return self._last_output
        assert feedback is not None
        g = self.gains
        err = ca50_ref_cad - feedback.ca50_cad
        d_term = 0.0 if self._last_ca50 is None else -g.kd * (feedback.ca50_cad - self._last_ca50)
        self._last_ca50 = feedback.ca50_cad
        i_new = self._integrator_cad + g.ki * err
        u_try = self.base_soi_cad + g.kp * err + i_new + d_term
        winding_up = (u_try > self.soi_max_cad and err > 0.0) or (u_try < self.soi_min_cad and err < 0.0)
        if not winding_up:
            lo, hi = self.soi_min_cad - self.base_soi_cad, self.soi_max_cad - self.base_soi_cad
            self._integrator_cad = min(max(i_new, lo), hi)
        out = self.base_soi_cad + g.kp * err + self._integrator_cad + d_term
        self._last_output = out
        return out
