"""NMEA 0183 line ports for the nodes: one small interface over `bus.transports.nmea_ports`.

A node sees a port as `LinePort`: `read_lines() -> list[str]` (every complete line waiting, without
CR LF, never blocking) and `write_line(line)` (adds CR LF), plus `name` (the spec it was opened with, which
is what `--accept-from port:SPEC` names) and `close()`. `open_line_port(spec)` opens the transport's port
for the spec and adapts it; `local:NAME` ports are in-process and synchronous: a line written on one end
is readable on every other end of the same NAME at once (what makes the in-process lockstep exact).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

_LOCAL_HUBS: dict[str, list[LocalPort]] = {}


class LinePort:
    name: str = ""

    def read_lines(self) -> list[str]:  # pragma: no cover - interface
        raise NotImplementedError

    def write_line(self, line: str) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        pass


class LocalPort(LinePort):
    """An in-process port: every port of one NAME hears the lines the others write (not its own)."""

    def __init__(self, hub: str) -> None:
        self.name = f"local:{hub}"
        self.hub = hub
        self.inbox: deque[str] = deque()
        self.peers = _LOCAL_HUBS.setdefault(hub, [])
        self.peers.append(self)
        self.tap: Callable[[str], None] | None = None

    def read_lines(self) -> list[str]:
        if not self.inbox:
            return []
        out = list(self.inbox)
        self.inbox.clear()
        return out

    def write_line(self, line: str) -> None:
        for p in self.peers:
            if p is not self:
                p.inbox.append(line)
        if self.tap is not None:
            self.tap(line)

    def close(self) -> None:
        if self in self.peers:
            self.peers.remove(self)
        if not self.peers:
            _LOCAL_HUBS.pop(self.hub, None)


class TransportPort(LinePort):
    """Adapter over a `bus.transports.nmea_ports` port object."""

    def __init__(self, spec: str, port: Any) -> None:
        self.name = spec
        self.port = port
        self.tap: Callable[[str], None] | None = None
        self._buf = ""

    def read_lines(self) -> list[str]:
        p = self.port
        if hasattr(p, "read_lines"):
            got = p.read_lines()
            return [ln.rstrip("\r\n") for ln in got]
        if hasattr(p, "readlines"):
            return [ln.rstrip("\r\n") for ln in p.readlines()]
        out = []
        while True:
            ln = p.read_line(0.0) if hasattr(p, "read_line") else None
            if not ln:
                return out
            out.append(ln.rstrip("\r\n"))

    def write_line(self, line: str) -> None:
        p = self.port
        if hasattr(p, "write_line"):
            p.write_line(line)
        else:
            p.write((line + "\r\n").encode("ascii") if hasattr(p, "write") else line)
        if self.tap is not None:
            self.tap(line)

    def close(self) -> None:
        c = getattr(self.port, "close", None)
        if c is not None:
            c()


def open_line_port(spec: str) -> LinePort:
    """Open an NMEA 0183 port by spec (`local:NAME`, `udp:HOST:PORT`, `tcp:...`, `serial:...`, `zenoh...`)."""
    if spec.startswith("local:"):
        name = spec[6:]
        if not name:
            raise ValueError("local port needs a name: local:NAME")
        return LocalPort(name)
    from bus.transports import nmea_ports  # the transport layer (udp, tcp, serial, zenoh)

    return TransportPort(spec, nmea_ports.open_port(spec))
