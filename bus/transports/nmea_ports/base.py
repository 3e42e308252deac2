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

log = logging.getLogger("bus.transports.nmea_ports")

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 10110
DEFAULT_BAUD = 4800
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)
DEFAULT_MAX_LINE = 1024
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


class LineAssembler:
    """Bytes in, whole lines out: splits on LF (a CR before it is dropped), bounded buffer.

    A line longer than `max_line` bytes is discarded up to its LF and counted once in
    ``stats["rx_overlong"]``; ``feed(data, end_of_record=True)`` ends the pending line with the data (a UDP
    datagram or a Zenoh sample holds whole sentences, with or without their final CR LF).
    """

    def __init__(self, stats: dict[str, int], max_line: int = DEFAULT_MAX_LINE) -> None:
        self.stats = stats
        self.max_line = max_line
        self._buf = bytearray()
        self._discarding = False

    def feed(self, data: bytes, end_of_record: bool = False) -> list[str]:
        self.stats["rx_bytes"] += len(data)
        out: list[str] = []
        start = 0
        while True:
            nl = data.find(b"\n", start)
            if nl < 0:
                break
            self._take(data[start:nl], out, complete=True)
            start = nl + 1
        tail = data[start:]
        if tail or end_of_record:
            self._take(tail, out, complete=end_of_record)
        return out

    def _take(self, chunk: bytes, out: list[str], complete: bool) -> None:
        if self._discarding:
            if complete:
                self._discarding = False
            return
        self._buf += chunk
        if len(self._buf) > self.max_line:
            self.stats["rx_overlong"] += 1
            self._buf.clear()
            self._discarding = not complete
            return
        if not complete:
            return
        raw = bytes(self._buf).rstrip(b"\r")
        self._buf.clear()
        if not raw.strip():
            return
        try:
            line = raw.decode("ascii")
        except UnicodeDecodeError:
            line = raw.decode("ascii", errors="replace")
            self.stats["rx_non_ascii"] += 1
        self.stats["rx_lines"] += 1
        out.append(line)

    def discard_partial(self) -> None:
        """The stream ended (connection closed): a pending partial line is dropped and counted."""
        if self._buf:
            self.stats["rx_truncated"] += 1
        self._buf.clear()
        self._discarding = False


def encode_line(line: str) -> bytes:
    """One sentence as bytes with CR LF; ValueError for a CR or LF inside it."""
    if not isinstance(line, str):
        raise ValueError(f"send_line expects str, got {type(line).__name__}")
    body = line.rstrip("\r\n")
    if "\r" in body or "\n" in body:
        raise ValueError("send_line: a line must not contain CR or LF")
    return body.encode("ascii", errors="replace") + b"\r\n"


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
