"""A node's J1939 settings (``j1939:`` in its configuration): NAME fields, address, identification.

Flat fields so that a file may change one of them and keep the node's defaults for the rest (each
node subclasses :class:`J1939Config` with its own defaults: the engine's NAME has function 0 and
is not arbitrary-address capable; the controller's is).
"""

from __future__ import annotations

from dataclasses import dataclass

from common.config import param

from .claim import SETTLE_S
from .name import FUNCTION_ENGINE, Name
from .tp import INTERVAL_S

#: The NAME function of the combustion-phasing controller (an industry-group-specific code, >= 128;
#: configurable on both sides: the controller's ``j1939.function``, the engine's ``peer_function``).
FUNCTION_COMBUSTION_CONTROLLER = 130


@dataclass(frozen=True)
class J1939Config:
    """J1939 settings of one node (YAML keys have the same names).

    Parameters
    ----------
    address : int or None
        Preferred source address, 0..253; ``None`` = the node's default (engine: the DBC's 0x00;
        controller: its ``source_address``).
    identity_number, manufacturer_code, ecu_instance, function_instance, function, vehicle_system,
    vehicle_system_instance, industry_group, arbitrary_address_capable
        The NAME fields (J1939-81, see :class:`j1939.name.Name`).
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
    identity_number: int = param(0, (1 << 21) - 1, default=1)
    manufacturer_code: int = param(0, (1 << 11) - 1, default=0)
    ecu_instance: int = param(0, 7, default=0)
    function_instance: int = param(0, 31, default=0)
    function: int = param(0, 255, default=FUNCTION_ENGINE)
    vehicle_system: int = param(0, 127, default=0)
    vehicle_system_instance: int = param(0, 15, default=0)
    industry_group: int = param(0, 7, default=1)
    arbitrary_address_capable: bool = False
    peer_function: int = param(0, 255, default=FUNCTION_COMBUSTION_CONTROLLER)
    component_id: tuple[str, ...] = param(length=4, default=("Navistar", "Maxxforce 13 HIL", "1", "1"))
    software_id: tuple[str, ...] = param(length=(1, 10), default=("maxxforce-hil 0.1.0",))
    settle_s: float = param(0.0, 5.0, "s", default=SETTLE_S)
    bam_interval_s: float = param(0.05, 0.2, "s", default=INTERVAL_S)

    @property
    def name(self) -> Name:
        """The NAME these fields make."""
        return Name(
            identity_number=self.identity_number,
            manufacturer_code=self.manufacturer_code,
            ecu_instance=self.ecu_instance,
            function_instance=self.function_instance,
            function=self.function,
            vehicle_system=self.vehicle_system,
            vehicle_system_instance=self.vehicle_system_instance,
            industry_group=self.industry_group,
            arbitrary_address_capable=self.arbitrary_address_capable,
        )


@dataclass(frozen=True)
class EngineJ1939(J1939Config):
    """The engine's J1939 defaults: NAME function 0 (engine), address 0x00 (engine #1), not
    arbitrary-address capable; follows the controller's claim."""


@dataclass(frozen=True)
class ControllerJ1939(J1939Config):
    """The controller's J1939 defaults: NAME function 130, arbitrary-address capable (it moves to a
    free address of 128..247 when it loses its own); follows the engine's claim."""

    function: int = param(0, 255, default=FUNCTION_COMBUSTION_CONTROLLER)
    arbitrary_address_capable: bool = True
    peer_function: int = param(0, 255, default=FUNCTION_ENGINE)
    component_id: tuple[str, ...] = param(length=4, default=("maxxforce-hil", "CA50 controller", "1", "1"))
