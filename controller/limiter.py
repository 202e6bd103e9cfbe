"""The controller's SOI limiter: the SOI window, then the per-cycle rate limit
(:func:`common.ratelimit.limit_step`, the same limiter the engine's command intake uses)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from common.ratelimit import limit_step

__all__ = ["LimitedSoi", "SoiLimiter", "SoiLimits"]


@dataclass(frozen=True)
class SoiLimits:
    """SOI window and rate limit.

    Parameters
    ----------
    min_cad, max_cad : float
        SOI window in CAD aTDC (default -12.0 .. 2.0).
    rate_cad_per_cycle : float
        Maximum change per engine cycle relative to the previous commanded SOI, CAD (default 2.0).
    """

    min_cad: float = -12.0
    max_cad: float = 2.0
    rate_cad_per_cycle: float = 2.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.min_cad) and math.isfinite(self.max_cad) and self.min_cad < self.max_cad):
            raise ValueError(f"Expected finite min_cad < max_cad, but got {self.min_cad!r}, {self.max_cad!r}")
        if not (math.isfinite(self.rate_cad_per_cycle) and self.rate_cad_per_cycle > 0.0):
            raise ValueError(f"Expected rate_cad_per_cycle > 0, but got {self.rate_cad_per_cycle!r}")

    def clip(self, soi_cad: float) -> float:
        """Clip to the window."""
        return min(max(soi_cad, self.min_cad), self.max_cad)


@dataclass(frozen=True)
class LimitedSoi:
    """Result of :meth:`SoiLimiter.apply`.

    Attributes
    ----------
    soi_cad : float
        Limited SOI in CAD aTDC.
    saturated : bool
        The request was outside the window (strictly) or not finite.
    rate_limited : bool
        The (window-clipped) request differed from the previous SOI by more than the rate limit.
    """

    soi_cad: float
    saturated: bool
    rate_limited: bool


class SoiLimiter:
    """Saturate an SOI request to the window, then rate-limit it relative to the previous command.

    The window always wins: the result is inside the window even if the previous SOI was not.
    A non-finite request (NaN/inf, e.g. a model evaluated far outside its range) holds the previous
    SOI (clipped to the window) and is flagged as saturated.

    Parameters
    ----------
    limits : SoiLimits
        Window and rate.
    """

    def __init__(self, limits: SoiLimits | None = None) -> None:
        self.limits = limits if limits is not None else SoiLimits()

    def apply(self, soi_request_cad: float, soi_prev_cad: float | None) -> LimitedSoi:
        """Limit one request.

        Parameters
        ----------
        soi_request_cad : float
            Unlimited SOI request, CAD aTDC.
        soi_prev_cad : float or None
            Previous commanded SOI of this cylinder, CAD aTDC; ``None`` = no rate limit (first command).

        Returns
        -------
        LimitedSoi

        Raises
        ------
        ValueError
            The request is not finite and there is no previous SOI to hold.
        """
        lim = self.limits
        if not math.isfinite(soi_request_cad):
            if soi_prev_cad is None:
                raise ValueError(
                    f"Expected a finite SOI request or a previous SOI, but got {soi_request_cad!r}"
                )
            return LimitedSoi(lim.clip(soi_prev_cad), saturated=True, rate_limited=False)
        target = lim.clip(soi_request_cad)
        saturated = target != soi_request_cad
        value, rate_limited = limit_step(target, soi_prev_cad, lim.rate_cad_per_cycle)
        return LimitedSoi(lim.clip(value), saturated=saturated, rate_limited=rate_limited)
