"""The controller configuration file (``--config FILE``): every key optional, ranges next to the fields.

```yaml
law: adaptive                 # adaptive | feedforward | pid | hybrid
soi_window_cad: [-12, 2]      # CAD aTDC
soi_rate_cad_per_cycle: 2.0
pid: {kp: 0.05, ki: 0.1, kd: 0.0}
hybrid: {motion_share: 0.6, offset_walk_cad: 0.05}   # see controller.hybrid.HybridConfig
firing_order: [1, 5, 3, 6, 2, 4]
model_file: models/default.yaml   # relative to this file
```
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from common.config import Invalid, check, check_text, load_file, param
from common.text import excerpt
from controller.hybrid import HybridConfig
from controller.limiter import SoiLimits
from controller.modes import LawName
from controller.pid import PidGains
from j1939.config import ControllerJ1939

__all__ = ["DEFAULT_FIRING_ORDER", "ConfigError", "ControllerConfig", "load_controller_config"]

#: The widest SOI window a configuration may give, CAD aTDC (a diesel's injection timing range).
SOI_RANGE_CAD = (-40.0, 20.0)

#: The Maxxforce 13's firing order (the controller cannot read the engine file; it checks this one
#: against the order COMBUSTION frames arrive in).
DEFAULT_FIRING_ORDER = (1, 5, 3, 6, 2, 4)


class ConfigError(ValueError):
    """A controller config file is malformed or has an unknown/invalid key."""


@dataclass(frozen=True)
class ControllerConfig:
    """Controller configuration (YAML keys have the same names).

    Parameters
    ----------
    law : LawName
        Default law (``adaptive``).
    soi_window_cad : tuple of float
        SOI window ``(min, max)`` in CAD aTDC, default (-12.0, 2.0).
    soi_rate_cad_per_cycle : float
        SOI rate limit in CAD per engine cycle, default 2.0.
    observer_gain : float
        Adaptive observer gain, paper 0.3 (Eq. (31)); 0 < g < 2.
    x_r_mean : float
        Mean residual gas fraction for Eqs. (16), (35), default 0.0642.
    pid : PidGains
        PID gains, default kp 0.05, ki 0.1, kd 0.0.
    hybrid : HybridConfig
        The hybrid law's observer and residual settings (:class:`controller.hybrid.HybridConfig`).
    ca50_ref_default_cad : float
        CA50 reference when none is commanded, CAD aTDC, default 8.0.
    ca50_timeout_cycles : int
        CA50 feedback is stale after more than this many cycles without a new sample, default 3.
    sensor_timeout_s : float
        Engine measurements are stale when older than this, s, default 0.5.
    source_address : int
        Controller's J1939 source address, default 0x27.
    base_soi_cad : float
        Starting SOI (first "previous SOI", PID base, NONE-mode command), CAD aTDC, default -6.0.
    firing_order : tuple of int
        The engine's firing order (cylinder numbers), default 1-5-3-6-2-4; checked against the
        order the COMBUSTION frames arrive in (fault FIRING_ORDER when they disagree).
    j1939 : ControllerJ1939
        J1939 NAME fields and identification (:class:`j1939.config.J1939Config`; defaults: function
        130, arbitrary-address capable, follows the claim of the engine, NAME function 0); its
        ``address`` (default: ``source_address``) is the preferred address.
    model_file : str or None
        Model coefficient file for :func:`controller.model.load_model` (``None`` = its default).
        A relative path in a config file is resolved against the config file's directory.
    """

    law: LawName = LawName.ADAPTIVE
    soi_window_cad: tuple[float, float] = param(*SOI_RANGE_CAD, "CAD", default=(-12.0, 2.0))
    soi_rate_cad_per_cycle: float = param(0.0, 40.0, "CAD", lo_open=True, default=2.0)
    observer_gain: float = param(0.0, 2.0, lo_open=True, hi_open=True, default=0.3)
    x_r_mean: float = param(0.0, 1.0, "fraction", hi_open=True, default=0.0642)
    pid: PidGains = field(default_factory=PidGains)
    hybrid: HybridConfig = field(default_factory=HybridConfig)
    ca50_ref_default_cad: float = param(-20.0, 40.0, "CAD", default=8.0)
    ca50_timeout_cycles: int = param(0, 1000, "cycles", default=3)
    sensor_timeout_s: float = param(0.0, 60.0, "s", lo_open=True, default=0.5)
    source_address: int = param(0, 253, default=0x27)
    base_soi_cad: float = param(*SOI_RANGE_CAD, "CAD", default=-6.0)
    firing_order: tuple[int, ...] = param(1, 6, length=6, default=DEFAULT_FIRING_ORDER)
    j1939: ControllerJ1939 = field(default_factory=ControllerJ1939)
    model_file: str | None = None

    def __post_init__(self) -> None:
        check(self)

    def validate(self) -> None:
        """Cross-field rules: window order, base SOI inside it, a printable model path, firing order a
        permutation."""
        lo, hi = window = self.soi_window_cad
        if not lo < hi:
            problem = f"expected [min, max] with min < max, got {excerpt(list(window))}"
            raise Invalid("soi_window_cad", problem)
        if not lo <= self.base_soi_cad <= hi:
            problem = f"expected inside soi_window_cad {lo:g}..{hi:g} CAD, got {excerpt(self.base_soi_cad)}"
            raise Invalid("base_soi_cad", problem)
        if self.model_file is not None:
            check_text("model_file", self.model_file, "a file path", max_chars=1024)
        order = self.firing_order
        if sorted(order) != list(range(1, len(order) + 1)):
            raise Invalid("firing_order", f"expected each cylinder 1..6 once, got {excerpt(list(order))}")

    @property
    def limits(self) -> SoiLimits:
        """The SOI window and rate as :class:`SoiLimits`."""
        return SoiLimits(self.soi_window_cad[0], self.soi_window_cad[1], self.soi_rate_cad_per_cycle)


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Load a :class:`ControllerConfig` from YAML; ``None`` returns the defaults.

    Every key is optional (defaults as in :class:`ControllerConfig`); ``pid`` is a mapping with
    optional ``kp``, ``ki``, ``kd``; ``soi_window_cad`` is ``[min, max]``; an empty file is the defaults.

    Raises
    ------
    ConfigError
        File unreadable or not a YAML mapping, unknown key, wrong type or invalid value; the
        message names the file and the key.
    """
    if path is None:
        return ControllerConfig()
    path = Path(path)
    what = "controller config file"
    config = load_file(ControllerConfig, path, what=what, error=ConfigError, empty_ok=True)
    if config.model_file is not None and not Path(config.model_file).is_absolute():
        config = replace(config, model_file=str(path.parent / config.model_file))
    return config
