"""The 64-bit J1939 NAME (J1939-81) of a controller application, as configuration and on the wire.

The field layout is the DBC's ``ADDRESS_CLAIMED`` message (one place); this module only names the
fields and orders NAMEs: the numerically lower NAME has the higher priority in an address contention.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import can

from common.config import check, param
from dbc import Codec

#: Function code of an engine (NAME bits 40-47).
FUNCTION_ENGINE = 0

#: Config field -> signal of ADDRESS_CLAIMED.
_SIGNALS = {
    "identity_number": "IdentityNumber",
    "manufacturer_code": "ManufacturerCode",
    "ecu_instance": "ECUInstance",
    "function_instance": "FunctionInstance",
    "function": "Function",
    "vehicle_system": "VehicleSystem",
    "vehicle_system_instance": "VehicleSystemInstance",
    "industry_group": "IndustryGroup",
    "arbitrary_address_capable": "ArbitraryAddressCapable",
}


@dataclass(frozen=True)
class Name:
    """A J1939 NAME: each field with the range of its bits (J1939-81).

    Attributes
    ----------
    identity_number : 21 bits, the ECU's serial number.
    manufacturer_code : 11 bits.
    ecu_instance : 3 bits.
    function_instance : 5 bits.
    function : 8 bits (0 = engine; 128..253 depend on the industry group).
    vehicle_system : 7 bits.
    vehicle_system_instance : 4 bits.
    industry_group : 3 bits (1 = on-highway).
    arbitrary_address_capable : whether the node may claim another address when it loses its own.
    """

    identity_number: int = param(0, (1 << 21) - 1, default=0)
    manufacturer_code: int = param(0, (1 << 11) - 1, default=0)
    ecu_instance: int = param(0, 7, default=0)
    function_instance: int = param(0, 31, default=0)
    function: int = param(0, 255, default=FUNCTION_ENGINE)
    vehicle_system: int = param(0, 127, default=0)
    vehicle_system_instance: int = param(0, 15, default=0)
    industry_group: int = param(0, 7, default=1)
    arbitrary_address_capable: bool = False

    def __post_init__(self) -> None:
        check(self)

    def signals(self) -> dict[str, int]:
        """The ADDRESS_CLAIMED signal values of this NAME."""
        values = {_SIGNALS[k]: int(v) for k, v in asdict(self).items()}
        values["NameReserved"] = 0
        return values

    def to_bytes(self, codec: Codec) -> bytes:
        """The 8 data bytes of the address claim (the DBC's layout)."""
        return bytes(codec.encode("ADDRESS_CLAIMED", self.signals()).data)

    def value(self, codec: Codec) -> int:
        """The NAME as one 64-bit number (little-endian payload): lower = higher priority."""
        return int.from_bytes(self.to_bytes(codec), "little")

    @classmethod
    def from_frame(cls, codec: Codec, msg: can.Message) -> Name:
        """The NAME carried by an ADDRESS_CLAIMED frame."""
        signals = codec.decode(msg).signals
        fields = {k: int(signals[s]) for k, s in _SIGNALS.items()}
        fields["arbitrary_address_capable"] = bool(fields["arbitrary_address_capable"])
        return cls(**fields)

    def describe(self) -> str:
        """``function 0 instance 0/0 identity 0x000001 manufacturer 0 (AAC no)``."""
        aac = "yes" if self.arbitrary_address_capable else "no"
        return (
            f"function {self.function} instance {self.function_instance}/{self.ecu_instance} "
            f"identity 0x{self.identity_number:06X} manufacturer {self.manufacturer_code} "
            f"industry group {self.industry_group} (arbitrary address capable: {aac})"
        )
