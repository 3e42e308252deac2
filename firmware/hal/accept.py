"""Which sources may command the autopilot.

Commands arrive as NMEA 2000 127237 (and the stand's acknowledge, see `n2k_in`) or as NMEA 0183 HTC/ACN.
They are accepted only from configured sources:

* `name:0xC0509600...` : an NMEA 2000 device by its 64-bit NAME (the address it claimed is looked up in the
  HAL's address table, built from the 60928 claims seen on the bus, so a device keeps its rights when it has
  to move to another address, and a device that takes over its address does not inherit them);
* `addr:N` : an NMEA 2000 source address (0..251);
* `port:SPEC` : an NMEA 0183 port of the autopilot by its spec (e.g. `port:local:panel`,
  `port:udp:127.0.0.1:10111`);
* `any` : every source (for a bench; never the default).

Everything else is ignored, counted and logged. With no `--accept-from` at all, the autopilot accepts no
remote commands (a safe default for a steering system).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bus.cli_common import UsageError


@dataclass
class AcceptPolicy:
    names: set[int] = field(default_factory=set)
    addresses: set[int] = field(default_factory=set)
    ports: set[str] = field(default_factory=set)
    any: bool = False

    @classmethod
    def parse(cls, specs: list[str] | None) -> AcceptPolicy:
        pol = cls()
        for spec in specs or []:
            for item in spec.split(","):
                item = item.strip()
                if not item:
                    continue
                kind, _, value = item.partition(":")
                try:
                    if kind == "any" and not value:
                        pol.any = True
                    elif kind == "name":
                        name = int(value, 0)
                        if not 0 <= name < 1 << 64:
                            raise ValueError
                        pol.names.add(name)
                    elif kind == "addr":
                        a = int(value, 0)
                        if not 0 <= a <= 251:
                            raise ValueError
                        pol.addresses.add(a)
                    elif kind == "port" and value:
                        pol.ports.add(value)
                    else:
                        raise ValueError
                except ValueError:
                    raise UsageError(
                        f"bad --accept-from {item!r} (expected name:0xNAME, addr:N, port:SPEC or any)"
                    ) from None
        return pol

    def n2k_ok(self, src: int, name_of: dict[int, int]) -> bool:
        if self.any or src in self.addresses:
            return True
        name = name_of.get(src)
        return name is not None and name in self.names

    def port_ok(self, port: str) -> bool:
        return self.any or port in self.ports

    def describe(self) -> list[str]:
        out = ["any"] if self.any else []
        out += [f"name:0x{n:016X}" for n in sorted(self.names)]
        out += [f"addr:{a}" for a in sorted(self.addresses)]
        out += [f"port:{p}" for p in sorted(self.ports)]
        return out
