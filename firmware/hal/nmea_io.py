"""NMEA 0183 line ports for the autopilot node: a small adapter over `bus.transports.nmea_ports`.

A node sees a port as a `LinePort`: `read_lines() -> list[str]` (every complete line waiting, without
CR LF, never blocking), `write_line(line)` (the transport adds CR LF), `name` (the spec it was opened with,
which is what `--accept-from port:SPEC` names) and `close()`. `local:NAME` ports are in-process and
synchronous: a line written on one end is readable at once on every other end of the same NAME (what makes
the in-process lockstep exact); they still go through bytes and the transport's line assembler.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


class LinePort:
    """`read_lines` / `write_line` over a transport port (`recv_lines` / `send_line`)."""

    def __init__(self, spec: str, port: Any) -> None:
        self.name = spec
        self.port = port
        self.read_lines: Callable[[], list[str]] = self._read
        self.write_line: Callable[[str], None] = port.send_line

    def _read(self) -> list[str]:
        return self.port.recv_lines(0.0)  # type: ignore[no-any-return]

    def wait_lines(self, timeout: float) -> list[str]:
        """The lines waiting, blocking up to `timeout` s for the first one."""
        return self.port.recv_lines(timeout)  # type: ignore[no-any-return]

    @property
    def stats(self) -> dict[str, int]:
        return dict(getattr(self.port, "stats", {}))

    def close(self) -> None:
        self.port.close()


def open_line_port(spec: str, bind: bool = False) -> LinePort:
    """Open an NMEA 0183 port by spec (`local:NAME`, `udp:HOST:PORT`, `tcp:...`, `serial:...`, `zenoh...`).

    `bind=True` takes the binding side (`udp` -> `udp-listen`, `tcp` -> `tcp-server`): the autopilot, the
    receiver of heading and speed, binds; the plant talks to it."""
    from bus.transports import nmea_ports

    return LinePort(spec, nmea_ports.open_port(spec, bind=bind))
