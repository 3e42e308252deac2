"""NMEA 0183 port specs: `parse_nmea_spec` and `open_port` (one port class per kind)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from bus.transports.nmea_ports.base import BAUD_RATES, DEFAULT_BAUD, DEFAULT_HOST, DEFAULT_PORT, NmeaPort
from bus.transports.nmea_ports.local import LocalPort
from bus.transports.nmea_ports.pty_port import PtyPort
from bus.transports.nmea_ports.serial_port import SerialPort
from bus.transports.nmea_ports.tcp import TcpClientPort, TcpServerPort
from bus.transports.nmea_ports.udp import UdpListenerPort, UdpTalkerPort
from bus.transports.nmea_ports.zenoh_port import ZenohPort

KINDS = ("udp", "udp-listen", "tcp", "tcp-server", "serial", "pty", "zenoh", "local")


@dataclass(frozen=True)
class NmeaSpec:
    """A parsed port spec (see the package docstring, `bus.transports.nmea_ports`)."""

    kind: str
    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    device: str = ""
    baud: int = DEFAULT_BAUD
    endpoint: str | None = None
    name: str = ""


_HOSTPORT_RE = re.compile(r"^(?:\[(?P<v6>[0-9A-Fa-f:.]+)\]|(?P<host>[A-Za-z0-9_.\-]+))?(?::(?P<port>\d+))?$")


def _parse_hostport(spec: str, rest: str) -> tuple[str, int]:
    m = _HOSTPORT_RE.match(rest)
    if not m:
        raise ValueError(f"bad NMEA port spec {spec!r}: expected HOST:PORT, e.g. 127.0.0.1:10110")
    host = m.group("v6") or m.group("host") or DEFAULT_HOST
    port = int(m.group("port")) if m.group("port") is not None else DEFAULT_PORT
    if not 0 <= port <= 65535:
        raise ValueError(f"bad NMEA port spec {spec!r}: port {port} out of range 0..65535")
    return host, port


def parse_nmea_spec(spec: str) -> NmeaSpec:
    """Parse an NMEA 0183 port spec; ValueError with a one-line message when it is bad."""
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError("empty NMEA port spec (expected udp:HOST:PORT, tcp:..., serial:DEVICE, ...)")
    spec = spec.strip()
    kind, _, rest = spec.partition(":")
    kind = kind.lower()
    if kind in ("udp", "udp-listen", "tcp", "tcp-server"):
        host, port = _parse_hostport(spec, rest)
        return NmeaSpec(kind, host=host, port=port)
    if kind == "serial":
        if not rest:
            raise ValueError(f"bad NMEA port spec {spec!r}: expected serial:DEVICE[:BAUD]")
        device, baud = rest, DEFAULT_BAUD
        head, sep, tail = rest.rpartition(":")
        if sep and tail.isdigit() and head:
            device, baud = head, int(tail)
            if baud not in BAUD_RATES:
                raise ValueError(f"bad NMEA port spec {spec!r}: baud {baud} not one of "
                                 f"{', '.join(map(str, BAUD_RATES))}")
        return NmeaSpec("serial", device=device, baud=baud)
    if kind == "pty":
        if rest:
            raise ValueError(f"bad NMEA port spec {spec!r}: 'pty' takes no argument")
        return NmeaSpec("pty")
    if kind == "zenoh":
        if rest:
            from bus.transports.zenoh_config import parse_endpoints

            parse_endpoints(rest)  # raises ZenohConfigError (a ValueError)
        return NmeaSpec("zenoh", endpoint=rest or None)
    if kind == "local":
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", rest):
            raise ValueError(f"bad NMEA port spec {spec!r}: expected local:NAME")
        return NmeaSpec("local", name=rest)
    raise ValueError(f"unknown NMEA port kind {kind!r} in {spec!r} (expected one of {', '.join(KINDS)})")


def open_port(spec: str | NmeaSpec, *, bind: bool = False, **kwargs: Any) -> NmeaPort:
    """Open an NMEA 0183 port from a spec string.

    ``bind=True`` makes this side the binding one (``udp`` -> ``udp-listen``, ``tcp`` -> ``tcp-server``).
    Keywords go to the port class (``max_line``; for zenoh ``name``, ``mode``, ``listen``, ``connect``...).
    Raises ValueError for a bad spec, OSError (ConnectionError) when the port cannot be opened.
    """
    s = parse_nmea_spec(spec) if isinstance(spec, str) else spec
    kind = s.kind
    if bind:
        kind = {"udp": "udp-listen", "tcp": "tcp-server"}.get(kind, kind)
    if kind == "udp":
        return UdpTalkerPort(s.host, s.port, **kwargs)
    if kind == "udp-listen":
        return UdpListenerPort(s.host, s.port, **kwargs)
    if kind == "tcp":
        return TcpClientPort(s.host, s.port, **kwargs)
    if kind == "tcp-server":
        return TcpServerPort(s.host, s.port, **kwargs)
    if kind == "serial":
        return SerialPort(s.device, s.baud, **kwargs)
    if kind == "pty":
        return PtyPort(**kwargs)
    if kind == "zenoh":
        if s.endpoint is not None:
            kwargs.setdefault("endpoint", s.endpoint)
        try:
            return ZenohPort(**kwargs)
        except ConnectionError:
            raise
    if kind == "local":
        return LocalPort(s.name, **kwargs)
    raise ValueError(f"unknown NMEA port kind {kind!r}")  # pragma: no cover
