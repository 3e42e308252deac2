"""What every NMEA 0183 port shares: the `NmeaPort` base class (counters, line framing, close), the
`LineAssembler` (bytes in, whole lines out), `encode_line`, the defaults, the fd wait, the address
helpers."""

from __future__ import annotations

import ipaddress
import logging
import select
import socket
import time
from abc import ABC, abstractmethod
from types import TracebackType

# the line framing (compiled with the frame path), re-exported
from bus.transports.nmea_ports.framing import DEFAULT_MAX_LINE as DEFAULT_MAX_LINE
from bus.transports.nmea_ports.framing import LineAssembler as LineAssembler
from bus.transports.nmea_ports.framing import encode_line as encode_line

log = logging.getLogger("bus.transports.nmea_ports")

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 10110
DEFAULT_BAUD = 4800
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)
DEFAULT_ZENOH_PREFIX = "stand/nmea0183"
DEFAULT_ZENOH_NAME = "nmea0"
MAX_UDP_PEERS = 16
MAX_UDP_BATCH = 1400  # bytes of sentences per datagram in send_lines (below a 1500-byte Ethernet MTU)


class PortClosedError(OSError):
    """The port was closed."""


class _RateLimited:
    """Logs one warning per key per `interval` seconds (bad input must not flood the log)."""

    def __init__(self, interval: float = 10.0) -> None:
        self.interval = interval
        self._last: dict[str, float] = {}

    def warning(self, key: str, msg: str, *args: object) -> None:
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.interval:
            self._last[key] = now
            log.warning(msg, *args)


# --------------------------------------------------------------------------------------------------------
# Line assembly
# --------------------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------------------
# The port base class
# --------------------------------------------------------------------------------------------------------


class NmeaPort(ABC):
    """Common behaviour: counters, line framing, close, context manager."""

    kind = "?"

    def __init__(self, max_line: int = DEFAULT_MAX_LINE) -> None:
        self.stats: dict[str, int] = {
            "tx_lines": 0, "tx_bytes": 0, "tx_dropped": 0,
            "rx_lines": 0, "rx_bytes": 0, "rx_overlong": 0, "rx_non_ascii": 0, "rx_truncated": 0,
            "errors": 0,
        }
        self.max_line = max_line
        self._closed = False
        self._log = _RateLimited()

    # API ------------------------------------------------------------------------------------------------
    def send_line(self, line: str) -> None:
        data = encode_line(line)
        if self._closed:
            raise PortClosedError(f"{self.describe()} is closed")
        if self._send(data):
            self.stats["tx_lines"] += 1
            self.stats["tx_bytes"] += len(data)
        else:
            self.stats["tx_dropped"] += 1

    def send_lines(self, lines: list[str]) -> None:
        """Several sentences in order (one call per line here; UDP batches them into datagrams)."""
        for line in lines:
            self.send_line(line)

    def recv_lines(self, timeout: float = 0.0) -> list[str]:
        if self._closed:
            raise PortClosedError(f"{self.describe()} is closed")
        deadline = time.monotonic() + max(0.0, timeout)
        lines = self._drain()
        while not lines:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self._wait(remaining)
            lines = self._drain()
        return lines

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._close()

    @property
    def closed(self) -> bool:
        return self._closed

    def describe(self) -> str:
        return self.kind

    def peer_spec(self) -> str:
        """The spec the other end should open to talk to this port (e.g. for a child process's
        ``--nmea``): ``tcp-server:H:P`` -> ``tcp:H:P``, ``udp-listen`` -> ``udp``, ``pty`` ->
        ``serial:/dev/pts/N``; actual bound ports, so port 0 works."""
        raise NotImplementedError(f"{self.kind} port has no peer spec")

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.describe()}>"

    def __enter__(self) -> NmeaPort:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # what a kind implements -----------------------------------------------------------------------------
    @abstractmethod
    def _send(self, data: bytes) -> bool:
        """Write one encoded line; False if it was dropped."""

    @abstractmethod
    def _drain(self) -> list[str]:
        """The whole lines available now, without waiting."""

    @abstractmethod
    def _wait(self, timeout: float) -> None:
        """Wait up to `timeout` for input (may return early)."""

    @abstractmethod
    def _close(self) -> None: ...

    def _error(self, key: str, exc: BaseException) -> None:
        self.stats["errors"] += 1
        self._log.warning(key, "%s: %s: %s", self.describe(), key, exc)


def _wait_fds(fds: list[int], timeout: float) -> None:
    if not fds:
        time.sleep(min(timeout, 0.05))
        return
    try:
        select.select(fds, [], [], timeout)
    except (OSError, ValueError):
        time.sleep(min(timeout, 0.01))


def _family(host: str) -> socket.AddressFamily:
    try:
        return socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    except ValueError:
        return socket.AF_INET


def _fmt_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"
