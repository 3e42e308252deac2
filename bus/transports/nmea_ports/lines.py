"""`LinePort`: the nodes' line interface over a port of this package (the autopilot's, the plant's).

A node sees an NMEA 0183 port as `read_lines() -> list[str]` (every complete line waiting, without CR LF,
never blocking), `wait_lines(timeout)` (blocking up to `timeout` s for the first), `write_line(line)` (the
transport adds CR LF), `write_lines(lines)` (a tick's sentences together: a UDP port packs them into as few
datagrams as it can), `name` (the spec it was opened with, which is what the autopilot's
`--accept-from port:SPEC` names), `stats` and `close()`. `local:NAME` ports are in-process and synchronous:
a line written on one end is readable at once on every other end of the same NAME (what makes the
in-process lockstep exact); they still go through bytes and the transport's line assembler.
"""

from __future__ import annotations

from bus.transports.nmea_ports.base import NmeaPort
from bus.transports.nmea_ports.spec import open_port


class LinePort:
    """`read_lines` / `write_line` over a transport port (`recv_lines` / `send_line`)."""

    def __init__(self, spec: str, port: NmeaPort) -> None:
        self.name = spec
        self.port = port
        self.write_line = port.send_line
        self.write_lines = port.send_lines

    def read_lines(self) -> list[str]:
        return self.port.recv_lines(0.0)

    def wait_lines(self, timeout: float) -> list[str]:
        """The lines waiting, blocking up to `timeout` s for the first one."""
        return self.port.recv_lines(timeout)

    @property
    def stats(self) -> dict[str, int]:
        return dict(self.port.stats)

    def close(self) -> None:
        self.port.close()


def open_line_port(spec: str, bind: bool = False) -> LinePort:
    """Open an NMEA 0183 port by spec (`local:NAME`, `udp:HOST:PORT`, `tcp:...`, `serial:...`, `zenoh...`).

    `bind=True` takes the binding side (`udp` -> `udp-listen`, `tcp` -> `tcp-server`): the autopilot, the
    receiver of heading and speed, binds; the plant talks to it."""
    return LinePort(spec, open_port(spec, bind=bind))


__all__ = ["LinePort", "open_line_port"]
