"""A node's J1939 settings (``j1939:`` in its configuration): NAME, address, identification.

The NAME is one section, ``j1939: {name: {identity_number: 7}}``, whose fields and ranges are
:class:`j1939.name.Name`'s (one place). Each node has its own NAME defaults (:class:`EngineName`:
function 0, not arbitrary-address capable; :class:`ControllerName`: function 130, arbitrary-address
capable), so a file that sets one field keeps the node's defaults for the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from common.config import param

from .claim import SETTLE_S
from .name import FUNCTION_ENGINE, Name
from .tp import INTERVAL_S

#: The NAME function of the combustion-phasing controller (an industry-group-specific code, >= 128;
#: configurable on both sides: the controller's ``j1939.name.function``, the engine's ``peer_function``).
FUNCTION_COMBUSTION_CONTROLLER = 130


@dataclass(frozen=True)
class EngineName(Name):
    """The engine's NAME defaults: function 0 (engine), identity number 1, not arbitrary-address capable."""

    identity_number: int = param(0, (1 << 21) - 1, default=1)


@dataclass(frozen=True)
class ControllerName(Name):
    """The controller's NAME defaults: function 130, identity number 1, arbitrary-address capable (it
    moves to a free address of 128..247 when it loses its own)."""

    identity_number: int = param(0, (1 << 21) - 1, default=1)
    function: int = param(0, 255, default=FUNCTION_COMBUSTION_CONTROLLER)
    arbitrary_address_capable: bool = True


@dataclass(frozen=True)
class J1939Config:
    """J1939 settings of one node (YAML keys have the same names).

    Parameters
    ----------
    address : int or None
        Preferred source address, 0..253; ``None`` = the node's default (engine: the DBC's 0x00;
        controller: its ``source_address``).
    name : Name
        The NAME (J1939-81, :class:`j1939.name.Name`), with the node's defaults.
    peer_function : int
        NAME function of the peer the node follows by its claim (engine: the controller's,
        controller: 0 = engine).
    component_id : tuple of str
        Component identification (PGN 65259): make, model, serial number, unit number.
    software_id : tuple of str
        Software identification fields (PGN 65242).
    settle_s : float
        Wait after a claim before normal traffic, s (J1939-81: 0.25).
    bam_interval_s : float
        Time between transport-protocol packets, s (J1939-21: 0.05..0.2).
    """

    address: int | None = param(0, 253, default=None)
    name: Name = field(default_factory=EngineName)
    peer_function: int = param(0, 255, default=FUNCTION_COMBUSTION_CONTROLLER)
    component_id: tuple[str, ...] = param(length=4, default=("Navistar", "Maxxforce 13 HIL", "1", "1"))
    software_id: tuple[str, ...] = param(length=(1, 10), default=("maxxforce-hil 0.1.0",))
    settle_s: float = param(0.0, 5.0, "s", default=SETTLE_S)
    bam_interval_s: float = param(0.05, 0.2, "s", default=INTERVAL_S)


@dataclass(frozen=True)
class EngineJ1939(J1939Config):
    """The engine's J1939 defaults: :class:`EngineName`, address 0x00 (engine #1); follows the
    controller's claim."""

    name: EngineName = field(default_factory=EngineName)


@dataclass(frozen=True)
class ControllerJ1939(J1939Config):
    """The controller's J1939 defaults: :class:`ControllerName`; follows the engine's claim."""

    name: ControllerName = field(default_factory=ControllerName)
    peer_function: int = param(0, 255, default=FUNCTION_ENGINE)
    component_id: tuple[str, ...] = param(length=4, default=("maxxforce-hil", "CA50 controller", "1", "1"))
