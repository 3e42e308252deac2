"""The 64-bit ISO NAME and the address-claim state machine (ISO 11783-5 / J1939-81, NMEA 2000 practice).

NAME bits (LSB first): unique number 0-20, manufacturer code 21-31, device instance lower 32-34, upper
35-39, device function 40-47, spare 48, device class 49-55, system instance 56-59, industry group 60-62,
arbitrary address capable 63. Sent little-endian as the 8 data bytes of PGN 60928.

`AddressClaimer` is pure logic on an injected time: it returns the claims to send (as (source address,
NAME bytes) pairs) and never touches a bus. Rules:

* claim the preferred address at start; no other traffic until `claim_wait` (250 ms) has passed without a
  contending claim;
* a claim from another NAME for our address: the lower NAME (as an unsigned 64-bit number) keeps it; if we
  win we claim again, if we lose we claim the next address nobody has claimed (arbitrary-address capable),
  or, with none left, send "cannot claim" from the null address 254 and stay silent;
* every claim seen fills the address table (address -> NAME), which also serves the sniffer.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Final

from bus.n2k.ids import MAX_ADDRESS, NULL

__all__ = [
    "Name",
    "DEVICE_PRESETS",
    "PLACEHOLDER_MANUFACTURER",
    "make_name",
    "role_of",
    "describe_name",
    "AddressClaimer",
    "CLAIM_WAIT",
    "NameTable",
]

#: an unassigned manufacturer code (0-2044, not in canboat's list); a real product needs an NMEA one
PLACEHOLDER_MANUFACTURER: Final = 2000
CLAIM_WAIT: Final = 0.25  #: seconds to wait after a claim before other traffic

#: role -> (device class, device function), canboat DEVICE_CLASS / DEVICE_FUNCTION codes
DEVICE_PRESETS: Final[dict[str, tuple[int, int]]] = {
    "autopilot": (40, 150),
    "rudder": (40, 155),  # steering gear / rudder angle sensor
    "heading": (40, 160),  # gyro compass (heading sensors)
    "panel": (40, 140),  # mode controller: the bridge panel that commands the autopilot
    "follow-up": (40, 130),
    "speed": (60, 155),  # speed log
    "gnss": (60, 145),  # ownship position
    "rate-of-turn": (60, 160),
    "plotter": (60, 210),  # chart plotter: ECS (electronic chart system), the track-control source
    "gateway": (25, 135),  # NMEA 0183 gateway
    "pc": (25, 130),  # PC gateway (tools, the sniffer if it ever claims)
    "wind": (85, 130),  # external environment, atmospheric: the masthead wind instrument (130306)
}


@dataclass(frozen=True, slots=True)
class Name:
    unique_number: int
    manufacturer_code: int = PLACEHOLDER_MANUFACTURER
    device_instance_lower: int = 0
    device_instance_upper: int = 0
    device_function: int = 150
    device_class: int = 40
    system_instance: int = 0
    industry_group: int = 4
    arbitrary_address_capable: int = 1

    _WIDTHS = (
        ("unique_number", 0, 21),
        ("manufacturer_code", 21, 11),
        ("device_instance_lower", 32, 3),
        ("device_instance_upper", 35, 5),
        ("device_function", 40, 8),
        ("device_class", 49, 7),
        ("system_instance", 56, 4),
        ("industry_group", 60, 3),
        ("arbitrary_address_capable", 63, 1),
    )

    def __post_init__(self) -> None:
        for attr, _off, bits in self._WIDTHS:
            v = getattr(self, attr)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < (1 << bits):
                raise ValueError(f"NAME {attr} = {v!r} outside 0..{(1 << bits) - 1}")

    @property
    def value(self) -> int:
        """The NAME as an unsigned 64-bit number (what claim contention compares)."""
        x = 0
        for attr, off, _bits in self._WIDTHS:
            x |= getattr(self, attr) << off
        return x

    def to_bytes(self) -> bytes:
        return self.value.to_bytes(8, "little")

    @classmethod
    def from_int(cls, value: int) -> Name:
        if not 0 <= value < (1 << 64):
            raise ValueError(f"NAME {value} is not a 64-bit number")
        kw = {attr: (value >> off) & ((1 << bits) - 1) for attr, off, bits in cls._WIDTHS}
        return cls(**kw)

    @classmethod
    def from_bytes(cls, data: bytes) -> Name:
        if len(data) < 8:
            raise ValueError(f"a NAME is 8 bytes, got {len(data)}")
        return cls.from_int(int.from_bytes(data[:8], "little"))

    def with_unique(self, unique_number: int) -> Name:
        return replace(self, unique_number=unique_number)

    def __str__(self) -> str:
        return f"{describe_name(self)} (NAME 0x{self.value:016X})"


def make_name(
    role: str, unique_number: int, *, instance: int = 0, manufacturer_code: int = PLACEHOLDER_MANUFACTURER
) -> Name:
    """A NAME for a `DEVICE_PRESETS` role ("autopilot", "rudder", "heading", "speed", "gnss", ...)."""
    try:
        cls_, fn = DEVICE_PRESETS[role]
    except KeyError:
        raise ValueError(f"unknown device role {role!r} (known: {', '.join(DEVICE_PRESETS)})") from None
    return Name(
        unique_number=unique_number,
        manufacturer_code=manufacturer_code,
        device_instance_lower=instance & 7,
        device_instance_upper=(instance >> 3) & 31,
        device_function=fn,
        device_class=cls_,
    )


_ROLE_BY_CODE = {v: k for k, v in DEVICE_PRESETS.items()}


def role_of(name: Name) -> str | None:
    return _ROLE_BY_CODE.get((name.device_class, name.device_function))


def describe_name(name: Name) -> str:
    """A short node name for people: role (or class/function codes) and unique number."""
    role = role_of(name) or f"class{name.device_class}/fn{name.device_function}"
    inst = name.device_instance_lower | (name.device_instance_upper << 3)
    return f"{role}#{name.unique_number}" + (f".{inst}" if inst else "")


# states
IDLE: Final = "idle"
CLAIMING: Final = "claiming"
CLAIMED: Final = "claimed"
CANNOT_CLAIM: Final = "cannot-claim"


class AddressClaimer:
    """Address claim for one NAME. Feed it claims seen on the bus and the time; send what it returns."""

    def __init__(self, name: Name, preferred_address: int, claim_wait: float = CLAIM_WAIT) -> None:
        if not 0 <= preferred_address <= MAX_ADDRESS:
            raise ValueError(f"preferred address {preferred_address} outside 0..{MAX_ADDRESS}")
        self.name = name
        self.preferred_address = preferred_address
        self.claim_wait = claim_wait
        self.address = preferred_address
        self.state = IDLE
        self._t_claim = 0.0
        self.table: dict[int, int] = {}  # address -> NAME value of other nodes
        self.counters = {"claims_sent": 0, "contentions_won": 0, "contentions_lost": 0, "address_changes": 0}

    @property
    def claimed(self) -> bool:
        return self.state == CLAIMED

    def _claim(self, now: float) -> list[tuple[int, bytes]]:
        self._t_claim = now
        self.state = CLAIMING
        self.counters["claims_sent"] += 1
        return [(self.address, self.name.to_bytes())]

    def start(self, now: float) -> list[tuple[int, bytes]]:
        self.address = self.preferred_address
        return self._claim(now)

    def tick(self, now: float) -> bool:
        """Advance the 250 ms wait; True when the claim has just completed."""
        if self.state == CLAIMING and now - self._t_claim >= self.claim_wait:
            self.state = CLAIMED
            return True
        return False

    def _free_address(self) -> int | None:
        if not self.name.arbitrary_address_capable:
            return None
        n = MAX_ADDRESS + 1
        for k in range(1, n):
            a = (self.address + k) % n
            if a not in self.table:
                return a
        return None

    def on_claim(self, src: int, name_value: int, now: float) -> list[tuple[int, bytes]]:
        """A 60928 claim from `src` carrying `name_value`: update the table, resolve a contention."""
        if name_value == self.name.value:
            return []  # our own claim echoed back (a bus with receive_own_messages)
        if src == NULL or src > MAX_ADDRESS:
            # a "cannot claim" or a bogus source: forget where that NAME was
            for a, v in list(self.table.items()):
                if v == name_value:
                    del self.table[a]
            return []
        for a, v in list(self.table.items()):  # a NAME lives at one address
            if v == name_value and a != src:
                del self.table[a]
        self.table[src] = name_value
        if self.state in (IDLE, CANNOT_CLAIM) or src != self.address:
            return []
        mine = self.name.value
        if mine < name_value:
            self.counters["contentions_won"] += 1
            del self.table[src]  # they will move
            return self._claim(now) if self.state == CLAIMING else self._reclaim(now)
        # we lose (equal NAMEs are a configuration error: the one already there keeps the address)
        self.counters["contentions_lost"] += 1
        new = self._free_address()
        if new is None:
            self.state = CANNOT_CLAIM
            self.address = NULL
            self.counters["claims_sent"] += 1
            return [(NULL, self.name.to_bytes())]
        self.address = new
        self.counters["address_changes"] += 1
        return self._claim(now)

    def _reclaim(self, now: float) -> list[tuple[int, bytes]]:
        # already claimed and still ours: re-send, no new wait
        self.counters["claims_sent"] += 1
        return [(self.address, self.name.to_bytes())]

    def on_request(self) -> list[tuple[int, bytes]]:
        """Answer to a 59904 request for 60928: our claim, or "cannot claim" from 254."""
        if self.state == IDLE:
            return []
        self.counters["claims_sent"] += 1
        return [(self.address if self.state != CANNOT_CLAIM else NULL, self.name.to_bytes())]


class NameTable:
    """Passive map of source address <-> NAME, filled from the 60928 claims seen on a bus (the sniffer's)."""

    def __init__(self) -> None:
        self._by_addr: dict[int, int] = {}

    def on_claim(self, src: int, name_value: int) -> None:
        for a, v in list(self._by_addr.items()):
            if v == name_value or (a == src and v != name_value):
                del self._by_addr[a]
        if src <= MAX_ADDRESS:
            self._by_addr[src] = name_value

    def name_of(self, src: int) -> Name | None:
        v = self._by_addr.get(src)
        return None if v is None else Name.from_int(v)

    def node_name(self, src: int) -> str:
        """The sender's node name for people ("autopilot#1001"), or "?" before its claim was seen."""
        n = self.name_of(src)
        return "?" if n is None else describe_name(n)

    def address_of(self, name: Name | int) -> int | None:
        value = name.value if isinstance(name, Name) else name
        for a, v in self._by_addr.items():
            if v == value:
                return a
        return None

    def items(self) -> list[tuple[int, Name]]:
        return [(a, Name.from_int(v)) for a, v in sorted(self._by_addr.items())]
