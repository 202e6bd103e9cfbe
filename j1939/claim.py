"""Address claim (SAE J1939-81): one controller application's claim of a source address.

Pure state, no frames and no clock: the caller passes ``now`` (s) and sends what the methods return
(the source address to send the NAME from: the claimed address, or the null address 0xFE for a
Cannot Claim). The rules:

- At start-up the node claims its preferred address and waits :attr:`AddressClaim.settle_s`
  (250 ms) for a contending claim before any other traffic.
- A claim for our address with a numerically lower NAME wins: an arbitrary-address-capable node
  claims the lowest free address of the self-configurable range (128..247) and waits again; any
  other node sends Cannot Claim and stays silent. A claim with a higher NAME loses: we claim again.
- A Request for Address Claimed is answered with our claim (or the Cannot Claim).
- Every claim seen is kept in an address table (address -> NAME), so a node finds its peers by
  NAME (e.g. the engine by its function) instead of by a fixed address.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from dbc.j1939 import GLOBAL_ADDRESS, NULL_ADDRESS

SETTLE_S = 0.25  #: J1939-81: wait this long after a claim for a contending claim, s
SELF_CONFIGURABLE = range(128, 248)  #: addresses an arbitrary-address-capable node may pick


class ClaimState(enum.Enum):
    IDLE = "idle"  #: nothing sent yet
    CLAIMING = "claiming"  #: claim sent, within the settle time
    CLAIMED = "claimed"  #: the address is ours
    CANNOT_CLAIM = "cannot_claim"  #: lost without an address: only Cannot Claim may be sent


@dataclass
class AddressClaim:
    """The claim state of one node (see the module docstring).

    :param name: our NAME as its 64-bit number (lower = higher priority).
    :param preferred_address: the address claimed at start-up (0..253).
    :param arbitrary: NAME bit 63, whether another address may be claimed after losing.
    """

    name: int
    preferred_address: int
    arbitrary: bool
    settle_s: float = SETTLE_S
    state: ClaimState = ClaimState.IDLE
    address: int | None = None
    claimed_at: float = 0.0
    #: address -> NAME of every other node's claim seen (ours is not in it)
    table: dict[int, int] = field(default_factory=dict)
    contentions_lost: int = 0
    contentions_won: int = 0

    def start(self, now: float) -> list[int]:
        """Claim the preferred address; returns the source addresses to send our claim from."""
        return self._claim(self.preferred_address, now)

    def may_transmit(self, now: float) -> bool:
        """Whether normal traffic may go out: an address is ours and the settle time is over."""
        if self.state is ClaimState.CLAIMING and now - self.claimed_at >= self.settle_s:
            self.state = ClaimState.CLAIMED
        return self.state is ClaimState.CLAIMED

    def sent(self, now: float) -> None:
        """Our claim went out at ``now``: a claim still settling waits ``settle_s`` from here."""
        if self.state is ClaimState.CLAIMING:
            self.claimed_at = now

    def settles_at(self) -> float | None:
        """When the current claim settles (``None`` when not claiming)."""
        return self.claimed_at + self.settle_s if self.state is ClaimState.CLAIMING else None

    def on_request(self) -> list[int]:
        """A Request for Address Claimed: the addresses to answer from."""
        if self.state is ClaimState.CANNOT_CLAIM:
            return [NULL_ADDRESS]
        return [self.address] if self.address is not None else []

    def on_claim(self, source_address: int, other: int, now: float) -> list[int]:
        """Another node's claim (or Cannot Claim, from 0xFE): update the table, resolve a contention.
        Returns the source addresses to send our claim from."""
        if other == self.name:
            return []  # our own claim echoed back
        for address in [a for a, n in self.table.items() if n == other]:
            del self.table[address]  # a node that moves or gives up no longer holds its old address
        if source_address in (NULL_ADDRESS, GLOBAL_ADDRESS):
            return []
        self.table[source_address] = other
        if source_address != self.address or self.state in (ClaimState.IDLE, ClaimState.CANNOT_CLAIM):
            return []
        if self.name < other:
            self.contentions_won += 1
            return [source_address]  # we keep it: claim again, the other node must move
        self.contentions_lost += 1
        if self.arbitrary:
            for candidate in SELF_CONFIGURABLE:
                if candidate not in self.table and candidate != source_address:
                    return self._claim(candidate, now)
        self.state = ClaimState.CANNOT_CLAIM
        self.address = None
        return [NULL_ADDRESS]

    def address_of(self, function: int, names: dict[int, int] | None = None) -> int | None:
        """The address of the highest-priority node of the table whose NAME has ``function``
        (NAME bits 40-47), or ``None``."""
        table = self.table if names is None else names
        found = [(n, a) for a, n in table.items() if (n >> 40) & 0xFF == function]
        return min(found)[1] if found else None

    def _claim(self, address: int, now: float) -> list[int]:
        self.address = address
        self.state = ClaimState.CLAIMING
        self.claimed_at = now
        return [address]
