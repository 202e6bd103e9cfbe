"""The J1939 command-line options both nodes take (``--j1939-address``, ``--j1939-identity``)."""

from __future__ import annotations

import argparse
import dataclasses
from typing import TypeVar

from common.config import Invalid, check

from .config import J1939Config

C = TypeVar("C", bound=J1939Config)


class J1939ArgumentError(ValueError):
    """A J1939 option out of its range (one line naming the option)."""


def _int(text: str) -> int:
    try:
        return int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer (0x.. for hex), got {text!r}") from None


def add_j1939_arguments(parser: argparse.ArgumentParser, address_help: str) -> None:
    group = parser.add_argument_group("J1939")
    group.add_argument("--j1939-address", type=_int, metavar="SA",
                       help=f"preferred J1939 source address 0..253, {address_help}")  # fmt: skip
    group.add_argument("--j1939-identity", type=_int, metavar="N",
                       help="NAME identity number 0..2097151")  # fmt: skip


def apply_j1939_arguments(args: argparse.Namespace, config: C) -> C:
    """``config`` with the options given on the command line.

    :raises J1939ArgumentError: ``"--j1939-address: expected 0..253, got 300"``.
    """
    updated = config
    given = (("--j1939-address", getattr(args, "j1939_address", None)),
             ("--j1939-identity", getattr(args, "j1939_identity", None)))  # fmt: skip
    for option, value in given:
        if value is None:
            continue
        try:
            if option == "--j1939-address":
                updated = dataclasses.replace(updated, address=value)
            else:
                updated = dataclasses.replace(
                    updated, name=dataclasses.replace(updated.name, identity_number=value)
                )
            check(updated)
        except (Invalid, ValueError) as exc:
            raise J1939ArgumentError(f"{option}: {getattr(exc, 'message', exc)}") from None
    return updated


def j1939_line(summary: dict) -> str:
    """The human line of a node's J1939 summary (:meth:`j1939.J1939Services.summary`)."""
    address = summary.get("address")
    where = f"address 0x{address:02X}" if address is not None else "no address"
    dtcs = ", ".join(f"SPN {spn} FMI {fmi}" for spn, fmi, _ in summary.get("active_dtcs", [])) or "none"
    return f"{where} ({summary.get('state')}), peers {summary.get('peers') or {}}, active DTCs: {dtcs}"
