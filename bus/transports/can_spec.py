"""Open a python-can bus from a ``--can`` spec, and (re-exported) an NMEA 0183 port from a ``--nmea`` spec.

CAN specs:

=========================  =======================================================================
``socketcan:CHANNEL``      Linux SocketCAN (``vcan0``, ``can0``); ``socketcan`` alone is ``vcan0``
``virtual[:NAME]``         python-can's in-process ``virtual`` bus (default name ``stand``)
``zenoh``                  `bus.transports.zenoh_bus.ZenohBus` on the default ``tcp/127.0.0.1:7447``
``zenoh:ENDPOINT``         the same on ENDPOINT (listen there if possible, else connect to it)
=========================  =======================================================================

A bad spec raises ValueError with a one-line message; a bus that cannot be opened raises python-can's
``CanInitializationError`` (an ``OSError`` from python-can for a missing SocketCAN interface is turned into
it too). Keywords go to the bus (``channel=`` for zenoh; ``receive_own_messages``; zenoh ``mode``, ...).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import can

from bus.transports.nmea_ports import NmeaPort, NmeaSpec, open_port, parse_nmea_spec

__all__ = ["CanSpec", "parse_can_spec", "open_can", "NmeaPort", "NmeaSpec", "open_port", "parse_nmea_spec"]

CAN_KINDS = ("socketcan", "virtual", "zenoh")
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass(frozen=True)
class CanSpec:
    kind: str
    channel: str | None = None
    endpoint: str | None = None


def parse_can_spec(spec: str) -> CanSpec:
    """Parse a ``--can`` spec; ValueError (one line) when it is bad."""
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError("empty CAN spec (expected socketcan:vcan0, virtual:NAME or zenoh[:ENDPOINT])")
    spec = spec.strip()
    kind, _, rest = spec.partition(":")
    kind = kind.lower()
    if kind == "socketcan":
        channel = rest or "vcan0"
        if not _NAME_RE.match(channel) or len(channel) > 15:
            raise ValueError(f"bad CAN spec {spec!r}: {channel!r} is not an interface name")
        return CanSpec("socketcan", channel=channel)
    if kind == "virtual":
        channel = rest or "stand"
        if not _NAME_RE.match(channel):
            raise ValueError(f"bad CAN spec {spec!r}: expected virtual:NAME")
        return CanSpec("virtual", channel=channel)
    if kind == "zenoh":
        if rest:
            from bus.transports.zenoh_config import parse_endpoints

            try:
                eps = parse_endpoints(rest)
            except ValueError as exc:
                raise ValueError(f"bad CAN spec {spec!r}: {exc}") from None
            if len(eps) != 1:
                raise ValueError(f"bad CAN spec {spec!r}: one endpoint expected")
            return CanSpec("zenoh", endpoint=eps[0])
        return CanSpec("zenoh")
    raise ValueError(f"unknown CAN transport {kind!r} in {spec!r} (expected one of {', '.join(CAN_KINDS)})")


def open_can(spec: str | CanSpec, **kwargs: Any) -> can.BusABC:
    """A python-can bus for the spec (see the module docstring). Never reads ~/.canrc."""
    s = parse_can_spec(spec) if isinstance(spec, str) else spec
    if s.kind == "zenoh":
        if s.endpoint is not None:
            kwargs.setdefault("endpoint", s.endpoint)
        return can.Bus(interface="zenoh", ignore_config=True, **kwargs)
    kwargs.setdefault("channel", s.channel)
    try:
        return can.Bus(interface=s.kind, ignore_config=True, **kwargs)
    except can.CanError:
        raise
    except OSError as exc:
        raise can.CanInitializationError(f"cannot open {s.kind} channel {kwargs['channel']}: {exc}") from exc
