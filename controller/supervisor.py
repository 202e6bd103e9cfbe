"""Per-cylinder mode selection, fault bits, and the controller configuration.

Pure: time is passed in as numbers (``sensors_age_s``), CA50 health flags are computed elsewhere
(the node's message-validity tracking) and passed in as booleans. Nothing here imports ``emulator``
or a CAN library.

Mode logic of one cylinder, checked in this order every engine cycle:

1. ``law is None`` -> :attr:`Mode.NONE`: command ``base_soi_cad`` (through the limiter).
2. Sensor inputs stale or invalid (``meas is None``, ``sensors_age_s > sensor_timeout_s`` or
   non-finite, or :meth:`Measurements.is_valid` false) -> :attr:`Mode.HOLD`: hold the last commanded
   SOI unchanged and raise :attr:`Fault.SENSOR_STALE`.
3. Closed-loop law (adaptive, pid, hybrid) selected but the CA50 feedback of this cylinder unhealthy
   (``fresh`` false, ``e2e_ok`` false, or no new sample for more than ``ca50_timeout_cycles``
   cycles, which includes "never received") -> :attr:`Mode.FF_FALLBACK`: Eq. (35) feedforward, with
   :attr:`Fault.CA50_STALE` and/or :attr:`Fault.CA50_E2E` (for the hybrid law: its own Eq. (35)
   model with the last learned offset, open loop, see :mod:`controller.hybrid`).
4. Otherwise the selected law: ADAPTIVE, FEEDFORWARD, PID or HYBRID.

Whenever a law (re-)enters from another mode it is reset: the adaptive observer is re-initialised
from the model, Eqs. (15)-(16), at the current measurements (its frozen estimates belong to an
operating point that may be gone, and the model is the safe prior; the Appendix contraction then
applies from the first fresh sample); the PID integrator is re-seeded bumplessly from the last
commanded SOI; the hybrid law keeps its learned offset (it is relative to the model, not to an
operating point) and forgets only its pending sample. The limiter adds :attr:`Fault.SATURATED` /
:attr:`Fault.RATE_LIMITED`. A law that
fails numerically (overflow etc. with a model far outside its range) yields a non-finite request,
which the limiter turns into "hold last SOI" with :attr:`Fault.SATURATED`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from controller.config import ConfigError, ControllerConfig, load_controller_config
from controller.hybrid import HybridLaw
from controller.laws import AdaptiveLaw, Ca50Feedback, FeedforwardLaw, Law, Measurements
from controller.limiter import SoiLimiter
from controller.model import CYLINDERS, ControlModel
from controller.modes import Fault, LawName, Mode
from controller.pid import PidLaw

__all__ = [
    "Ca50Input",
    "ConfigError",
    "ControllerConfig",
    "CylinderCommand",
    "CylinderController",
    "Fault",
    "LawName",
    "Mode",
    "Supervisor",
    "load_controller_config",
]


_LAW_MODE = {LawName.ADAPTIVE: Mode.ADAPTIVE, LawName.FEEDFORWARD: Mode.FEEDFORWARD, LawName.PID: Mode.PID,
             LawName.HYBRID: Mode.HYBRID}  # fmt: skip
_CLOSED_LOOP = (LawName.ADAPTIVE, LawName.PID, LawName.HYBRID)


# --------------------------------------------------------------------------------------------- runtime


@dataclass(frozen=True)
class Ca50Input:
    """CA50 feedback of one cylinder for one cycle, with health flags computed by the caller.

    Parameters
    ----------
    feedback : Ca50Feedback, optional
        Latest CA50 sample and the SOI that produced it; ``None`` = nothing received yet.
    fresh : bool
        The sample is within its timeout (caller's message-validity tracking).
    e2e_ok : bool
        Counter/checksum of the carrying message valid.
    """

    feedback: Ca50Feedback | None = None
    fresh: bool = True
    e2e_ok: bool = True


@dataclass(frozen=True)
class CylinderCommand:
    """Command record of one cylinder and cycle.

    Attributes
    ----------
    cylinder : int
        1..6.
    soi_cad : float
        Limited SOI command, CAD aTDC.
    mode : Mode
        Mode that produced it.
    faults : Fault
        Fault bits.
    x1_hat, x2_hat : float or None
        Observer estimates of the law that produced the command (adaptive: Eqs. 32-33; hybrid: the
        model's x1 and x2 plus its offset in x2 units); otherwise the adaptive law's (``None`` if it
        has none).
    """

    cylinder: int
    soi_cad: float
    mode: Mode
    faults: Fault
    x1_hat: float | None = None
    x2_hat: float | None = None


class CylinderController:
    """Mode selection, law execution and limiting for one cylinder (see module docstring).

    Parameters
    ----------
    cylinder : int
        1..6.
    model : ControlModel
        Model coefficients for the adaptive and feedforward laws.
    config : ControllerConfig
        Configuration.
    """

    def __init__(self, cylinder: int, model: ControlModel, config: ControllerConfig | None = None) -> None:
        model.cylinder(cylinder)
        self.cylinder = cylinder
        self.config = config if config is not None else ControllerConfig()
        cfg = self.config
        lo, hi = cfg.soi_window_cad
        self.limiter = SoiLimiter(cfg.limits)
        self.adaptive = AdaptiveLaw(model, cylinder, observer_gain=cfg.observer_gain, x_r_mean=cfg.x_r_mean)
        self.feedforward = FeedforwardLaw(model, cylinder, x_r_mean=cfg.x_r_mean)
        self.hybrid = HybridLaw(model, cylinder, cfg.hybrid, x_r_mean=cfg.x_r_mean)
        self.pid = PidLaw(cfg.pid, base_soi_cad=cfg.base_soi_cad, soi_min_cad=lo, soi_max_cad=hi)
        self._soi_cad = self.limiter.limits.clip(cfg.base_soi_cad)
        self._mode = Mode.NONE
        self._law_name: LawName | None = None
        self._cycles_since_ca50: int | None = None  # None: never received
        self._last_ca50_cycle: int | None = None

    @property
    def soi_cad(self) -> float:
        """Last commanded SOI in CAD aTDC (``base_soi_cad`` before the first command)."""
        return self._soi_cad

    @property
    def mode(self) -> Mode:
        """Mode of the last command."""
        return self._mode

    def _law(self, mode: Mode, name: LawName) -> Law:
        if mode is Mode.ADAPTIVE:
            return self.adaptive
        if mode is Mode.PID:
            return self.pid
        if mode is Mode.HYBRID or (mode is Mode.FF_FALLBACK and name is LawName.HYBRID):
            return self.hybrid
        return self.feedforward

    def _ca50_faults(self, ca50: Ca50Input) -> Fault:
        """Update the no-new-sample counter and return the CA50 fault bits."""
        fb = ca50.feedback
        new = (
            fb is not None
            and ca50.fresh
            and ca50.e2e_ok
            and (fb.cycle is None or fb.cycle != self._last_ca50_cycle)
        )
        if new:
            assert fb is not None
            self._cycles_since_ca50 = 0
            self._last_ca50_cycle = fb.cycle
        elif self._cycles_since_ca50 is not None:
            self._cycles_since_ca50 += 1
        faults = Fault.NONE
        since = self._cycles_since_ca50
        timed_out = since is None or since > self.config.ca50_timeout_cycles
        if not ca50.fresh or timed_out:
            faults |= Fault.CA50_STALE
        if not ca50.e2e_ok:
            faults |= Fault.CA50_E2E
        return faults

    def step(
        self,
        law: LawName | str | None,
        meas: Measurements | None,
        *,
        sensors_age_s: float,
        ca50: Ca50Input | None = None,
        ca50_ref_cad: float | None = None,
    ) -> CylinderCommand:
        """Run one engine cycle of this cylinder.

        Parameters
        ----------
        law : LawName, str or None
            Selected law (``"adaptive"``, ``"feedforward"``, ``"pid"``); ``None`` = off (Mode.NONE).
        meas : Measurements or None
            Latest engine measurements; ``None`` = none received.
        sensors_age_s : float
            Age of ``meas`` in s (now minus its receive time, computed by the caller).
        ca50 : Ca50Input, optional
            CA50 feedback and health of this cylinder (``None`` = no feedback at all).
        ca50_ref_cad : float, optional
            CA50 reference in CAD aTDC; ``None`` uses ``ca50_ref_default_cad``.

        Returns
        -------
        CylinderCommand
        """
        cfg = self.config
        ca50 = ca50 if ca50 is not None else Ca50Input(feedback=None, fresh=False)
        ref = cfg.ca50_ref_default_cad if ca50_ref_cad is None else ca50_ref_cad
        ca50_faults = self._ca50_faults(ca50)
        name = None if law is None else LawName(law)
        self._law_name = name

        if name is None:
            return self._finish(Mode.NONE, cfg.base_soi_cad, Fault.NONE)

        closed_loop = name in _CLOSED_LOOP
        reported_ca50 = ca50_faults if closed_loop else Fault.NONE
        sensors_ok = (
            meas is not None
            and math.isfinite(sensors_age_s)
            and sensors_age_s <= cfg.sensor_timeout_s
            and meas.is_valid()
        )
        if not sensors_ok:
            self._mode = Mode.HOLD
            return self._record(Mode.HOLD, self._soi_cad, Fault.SENSOR_STALE | reported_ca50)
        assert meas is not None

        mode = Mode.FF_FALLBACK if closed_loop and ca50_faults else _LAW_MODE[name]
        law_obj = self._law(mode, name)
        if mode != self._mode:
            law_obj.reset(self._soi_cad)
        feedback = ca50.feedback if not ca50_faults else None
        try:
            request = law_obj.command(meas, ref, self._soi_cad, feedback)
        except (ArithmeticError, ValueError):
            request = math.nan
        return self._finish(mode, request, reported_ca50)

    def _finish(self, mode: Mode, request: float, faults: Fault) -> CylinderCommand:
        limited = self.limiter.apply(request, self._soi_cad)
        if limited.saturated:
            faults |= Fault.SATURATED
        if limited.rate_limited:
            faults |= Fault.RATE_LIMITED
        self._soi_cad = limited.soi_cad
        self._mode = mode
        return self._record(mode, limited.soi_cad, faults)

    def _record(self, mode: Mode, soi_cad: float, faults: Fault) -> CylinderCommand:
        observer: AdaptiveLaw | HybridLaw = self.hybrid if self._law_name is LawName.HYBRID else self.adaptive
        return CylinderCommand(
            cylinder=self.cylinder,
            soi_cad=soi_cad,
            mode=mode,
            faults=faults,
            x1_hat=observer.x1_hat,
            x2_hat=observer.x2_hat,
        )


class Supervisor:
    """Six :class:`CylinderController` objects sharing one model and config.

    Parameters
    ----------
    model : ControlModel
        Model coefficients.
    config : ControllerConfig
        Configuration.
    """

    def __init__(self, model: ControlModel, config: ControllerConfig | None = None) -> None:
        self.config = config if config is not None else ControllerConfig()
        self.cylinders: tuple[CylinderController, ...] = tuple(
            CylinderController(n, model, self.config) for n in CYLINDERS
        )

    def step(
        self,
        law: LawName | str | None,
        meas: Measurements | None,
        *,
        sensors_age_s: float,
        ca50: Sequence[Ca50Input | None] | None = None,
        ca50_ref_cad: float | Sequence[float] | None = None,
    ) -> tuple[CylinderCommand, ...]:
        """Run one engine cycle for all six cylinders.

        Parameters
        ----------
        law, meas, sensors_age_s
            As in :meth:`CylinderController.step`.
        ca50 : sequence of Ca50Input, length 6, optional
            Index 0 is cylinder 1; ``None`` = no CA50 feedback for any cylinder.
        ca50_ref_cad : float, sequence of 6 floats, or None
            One reference for all cylinders, one per cylinder, or the default.

        Returns
        -------
        tuple of CylinderCommand, length 6 (cylinder 1 first)
        """
        n = len(self.cylinders)
        inputs = list(ca50) if ca50 is not None else [None] * n
        if len(inputs) != n:
            raise ValueError(f"Expected {n} CA50 inputs, but got {len(inputs)}")
        if ca50_ref_cad is None or isinstance(ca50_ref_cad, int | float):
            refs: list[float | None] = [ca50_ref_cad] * n
        else:
            refs = list(ca50_ref_cad)
            if len(refs) != n:
                raise ValueError(f"Expected {n} CA50 references, but got {len(refs)}")
        return tuple(
            c.step(law, meas, sensors_age_s=sensors_age_s, ca50=i, ca50_ref_cad=r)
            for c, i, r in zip(self.cylinders, inputs, refs, strict=True)
        )
