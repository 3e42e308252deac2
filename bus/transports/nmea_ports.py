"""NMEA 0183 ports: whole lines in and out over UDP, TCP, serial lines, ptys, Zenoh or in-process queues.

Every port has the same small API:

* ``send_line(line: str)``: writes one sentence and adds CR LF (a trailing CR/LF in ``line`` is stripped
  first; a CR or LF inside it is a caller's bug: ValueError). Characters that are not ASCII go out as ``?``.
  A line that cannot be sent (no peer, connection down, write error) is dropped and counted.
* ``send_lines(lines)``: the same for several sentences in order; a UDP port puts them into as few
  datagrams as it can (at most `MAX_UDP_BATCH` bytes each, whole sentences only: a reader splits a
  datagram into its lines), the other kinds send them one by one as ``send_line`` does.
* ``recv_lines(timeout=0.0) -> list[str]``: the whole lines received so far (without CR LF, blank lines
  skipped), waiting up to ``timeout`` seconds for the first one. Never a split sentence: a partial line
  stays buffered until its end arrives; a line longer than ``max_line`` bytes is discarded and counted in
  ``stats["rx_overlong"]``. Bytes that are not ASCII are decoded as U+FFFD (``errors="replace"``) and the
  line is counted in ``stats["rx_non_ascii"]``; the sentence parser then rejects it (checksum) and counts it.
* ``close()`` (idempotent; ports are context managers), ``stats`` (a dict of counters), ``describe()``.

Port specs (`parse_nmea_spec`, `open_port`):

* ``udp[:HOST[:PORT]]``: talker. Sends datagrams to HOST:PORT (default 127.0.0.1:10110, where OpenCPN and
  Signal K listen) from an ephemeral local port, and receives what the listener sends back to that port.
  Binds nothing on HOST:PORT.
* ``udp-listen[:HOST[:PORT]]``: listener. Binds HOST:PORT and receives; sends to every address a datagram
  came from (up to 16 peers). In a stand the autopilot (the receiver of heading and speed) listens and the
  plant talks.
* ``tcp[:HOST[:PORT]]``: client. Connects to a TCP server (reconnects by itself, every second at most).
* ``tcp-server[:HOST[:PORT]]``: server. Binds HOST:PORT, accepts any number of clients, sends to all.
* ``serial:DEVICE[:BAUD]``: pyserial (a device path or a pyserial URL such as ``loop://``); 4800 baud by
  default; 4800, 9600, 19200, 38400, 57600 and 115200 accepted.
* ``pty``: a new pseudo-terminal. This port holds its master side; another program opens ``port.device``
  (the slave, e.g. ``/dev/pts/5``) as ``serial:/dev/pts/5``. For two external programs use
  `bus.transports.pty_pair.PtyPair` (a virtual null-modem cable).
* ``zenoh[:ENDPOINT]``: one Zenoh sample per line on key ``stand/nmea0183/<name>`` (``name`` keyword,
  default ``nmea0``); the session as for the CAN bus (`bus.transports.zenoh_config`).
* ``local:NAME``: in-process, deterministic, no threads. Every other local port of that NAME gets the line;
  ``recv_lines`` never waits (nothing else could fill it meanwhile).

``open_port(spec, bind=True)`` turns ``udp`` into ``udp-listen`` and ``tcp`` into ``tcp-server``, so that
two nodes given the same ``--nmea`` spec can take the two sides. No port uses threads except Zenoh (its own
callback thread, handed over through a queue) and the optional `PtyPair` relay.
"""

from __future__ import annotations

import errno
import ipaddress
import logging
import os
import queue
import re
import select
import socket
import time
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass
from types import TracebackType
from typing import Any

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 10110
DEFAULT_BAUD = 4800
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)
DEFAULT_MAX_LINE = 1024
DEFAULT_ZENOH_PREFIX = "stand/nmea0183"
DEFAULT_ZENOH_NAME = "nmea0"
MAX_UDP_PEERS = 16
MAX_UDP_BATCH = 1400  # bytes of sentences per datagram in send_lines (below a 1500-byte Ethernet MTU)
KINDS = ("udp", "udp-listen", "tcp", "tcp-server", "serial", "pty", "zenoh", "local")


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


# --------------------------------------------------------------------------------------------------------
# UDP
# --------------------------------------------------------------------------------------------------------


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


class _UdpBase(NmeaPort):
    def __init__(self, sock: socket.socket, max_line: int) -> None:
        super().__init__(max_line)
        self.sock = sock
        self.sock.setblocking(False)
        self._asm = LineAssembler(self.stats, self.max_line)

    @property
    def address(self) -> tuple[str, int]:
        """The local (host, port) this port's socket is bound to."""
        name = self.sock.getsockname()
        return str(name[0]), int(name[1])

    def _recv_datagrams(self) -> list[tuple[bytes, Any]]:
        out: list[tuple[bytes, Any]] = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:  # ICMP port unreachable from an earlier send, and the like
                if exc.errno not in (errno.ECONNREFUSED,):
                    self._error("recv", exc)
                break
            out.append((data, addr))
        return out

    def send_lines(self, lines: list[str]) -> None:
        """The sentences in order, in as few datagrams as fit `MAX_UDP_BATCH` bytes (whole sentences)."""
        if self._closed:
            raise PortClosedError(f"{self.describe()} is closed")
        datas = [encode_line(line) for line in lines]
        i, n = 0, len(datas)
        stats = self.stats
        while i < n:
            j, size = i + 1, len(datas[i])
            while j < n and size + len(datas[j]) <= MAX_UDP_BATCH:
                size += len(datas[j])
                j += 1
            if self._send(b"".join(datas[i:j]) if j - i > 1 else datas[i]):
                stats["tx_lines"] += j - i
                stats["tx_bytes"] += size
            else:
                stats["tx_dropped"] += j - i
            i = j

    def _drain(self) -> list[str]:
        lines: list[str] = []
        feed = self._asm.feed
        for data, addr in self._recv_datagrams():
            self._on_peer(addr)
            # A datagram holds whole sentences: its end ends the last one (and resets the assembler).
            lines += feed(data, end_of_record=True)
        return lines

    def _on_peer(self, addr: Any) -> None:
        pass

    def _sendto(self, data: bytes, addr: Any) -> bool:
        try:
            self.sock.sendto(data, addr)
            return True
        except OSError as exc:
            if exc.errno != errno.ECONNREFUSED:
                self._error("send", exc)
            return False

    def _wait(self, timeout: float) -> None:
        _wait_fds([self.sock.fileno()], timeout)

    def _close(self) -> None:
        self.sock.close()


class UdpTalkerPort(_UdpBase):
    """``udp:HOST:PORT``: sends to HOST:PORT, receives the replies sent to its own ephemeral port."""

    kind = "udp"

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 max_line: int = DEFAULT_MAX_LINE) -> None:
        sock = socket.socket(_family(host), socket.SOCK_DGRAM)
        try:
            if _is_loopback(host):
                sock.bind(("::1" if _family(host) == socket.AF_INET6 else "127.0.0.1", 0))
            self.target = socket.getaddrinfo(host, port, _family(host), socket.SOCK_DGRAM)[0][4]
        except OSError:
            sock.close()
            raise
        super().__init__(sock, max_line)
        self.host, self.port = host, port

    def describe(self) -> str:
        return f"udp:{self.host}:{self.port}"

    def peer_spec(self) -> str:
        return f"udp-listen:{_fmt_host(self.host)}:{self.port}"

    def _send(self, data: bytes) -> bool:
        return self._sendto(data, self.target)


class UdpListenerPort(_UdpBase):
    """``udp-listen:HOST:PORT``: binds HOST:PORT; answers to the addresses datagrams came from."""

    kind = "udp-listen"

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 max_line: int = DEFAULT_MAX_LINE) -> None:
        sock = socket.socket(_family(host), socket.SOCK_DGRAM)
        try:
            sock.bind((host, port))
        except OSError:
            sock.close()
            raise
        super().__init__(sock, max_line)
        self.host = host
        self.peers: deque[Any] = deque(maxlen=MAX_UDP_PEERS)

    def describe(self) -> str:
        host, port = self.address
        return f"udp-listen:{host}:{port}"

    def peer_spec(self) -> str:
        host, port = self.address
        return f"udp:{_fmt_host(host)}:{port}"

    def _on_peer(self, addr: Any) -> None:
        if addr not in self.peers:
            self.peers.append(addr)

    def _send(self, data: bytes) -> bool:
        if not self.peers:
            return False
        sent = False
        for addr in list(self.peers):
            sent = self._sendto(data, addr) or sent
        return sent


# --------------------------------------------------------------------------------------------------------
# TCP
# --------------------------------------------------------------------------------------------------------


class _TcpConn:
    def __init__(self, sock: socket.socket, port: NmeaPort) -> None:
        self.sock = sock
        self.asm = LineAssembler(port.stats, port.max_line)


def _send_all(sock: socket.socket, data: bytes, timeout: float) -> None:
    """Send everything within `timeout` seconds (the socket stays non-blocking)."""
    view = memoryview(data)
    deadline = time.monotonic() + timeout
    while view:
        try:
            n = sock.send(view)
            view = view[n:]
        except (BlockingIOError, InterruptedError):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError("send timed out") from None
            select.select([], [sock], [], remaining)


def _read_conn(conn: _TcpConn) -> tuple[list[str], bool]:
    """Lines from a connection; the flag is False when it closed."""
    lines: list[str] = []
    while True:
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return lines, True
        except OSError:
            conn.asm.discard_partial()
            return lines, False
        if not data:
            conn.asm.discard_partial()
            return lines, False
        lines += conn.asm.feed(data)


class TcpClientPort(NmeaPort):
    """``tcp:HOST:PORT``: a client; when the connection is down, lines are dropped (counted) and the
    port reconnects at most every `retry_interval` seconds."""

    kind = "tcp"

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, max_line: int = DEFAULT_MAX_LINE,
                 connect_timeout: float = 1.0, retry_interval: float = 1.0,
                 write_timeout: float = 1.0) -> None:
        super().__init__(max_line)
        self.host, self.port = host, port
        self.connect_timeout = connect_timeout
        self.retry_interval = retry_interval
        self.write_timeout = write_timeout
        self.stats.update(connects=0, disconnects=0)
        self._conn: _TcpConn | None = None
        self._last_try = -1e9
        self._connect()

    def describe(self) -> str:
        return f"tcp:{self.host}:{self.port}"

    def peer_spec(self) -> str:
        return f"tcp-server:{_fmt_host(self.host)}:{self.port}"

    @property
    def connected(self) -> bool:
        return self._conn is not None

    def _connect(self) -> None:
        if self._conn is not None or time.monotonic() - self._last_try < self.retry_interval:
            return
        self._last_try = time.monotonic()
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.connect_timeout)
        except OSError as exc:
            self._log.warning("connect", "%s: cannot connect: %s", self.describe(), exc)
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn = _TcpConn(sock, self)
        self.stats["connects"] += 1

    def _drop(self) -> None:
        if self._conn is not None:
            self._conn.sock.close()
            self._conn = None
            self.stats["disconnects"] += 1

    def _send(self, data: bytes) -> bool:
        self._connect()
        if self._conn is None:
            return False
        try:
            _send_all(self._conn.sock, data, self.write_timeout)
            return True
        except OSError as exc:
            self._error("send", exc)
            self._drop()
            return False

    def _drain(self) -> list[str]:
        self._connect()
        if self._conn is None:
            return []
        lines, alive = _read_conn(self._conn)
        if not alive:
            self._drop()
        return lines

    def _wait(self, timeout: float) -> None:
        if self._conn is None:
            time.sleep(min(timeout, self.retry_interval, 0.05))
        else:
            _wait_fds([self._conn.sock.fileno()], timeout)

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.sock.close()
            self._conn = None


class TcpServerPort(NmeaPort):
    """``tcp-server:HOST:PORT``: accepts clients (no threads: accepted while sending or receiving),
    sends every line to all of them, receives from each with its own line buffer."""

    kind = "tcp-server"

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, max_line: int = DEFAULT_MAX_LINE,
                 max_clients: int = 16, write_timeout: float = 1.0) -> None:
        super().__init__(max_line)
        self.host = host
        self.max_clients = max_clients
        self.write_timeout = write_timeout
        self.stats.update(accepted=0, disconnects=0)
        sock = socket.socket(_family(host), socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host, port))
            sock.listen(max_clients)
        except OSError:
            sock.close()
            raise
        sock.setblocking(False)
        self.sock = sock
        self.clients: list[_TcpConn] = []

    @property
    def address(self) -> tuple[str, int]:
        name = self.sock.getsockname()
        return str(name[0]), int(name[1])

    def describe(self) -> str:
        host, port = self.address
        return f"tcp-server:{host}:{port}"

    def peer_spec(self) -> str:
        host, port = self.address
        return f"tcp:{_fmt_host(host)}:{port}"

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self.sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                self._error("accept", exc)
                return
            if len(self.clients) >= self.max_clients:
                sock.close()
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.clients.append(_TcpConn(sock, self))
            self.stats["accepted"] += 1

    def _remove(self, conn: _TcpConn) -> None:
        conn.sock.close()
        self.clients.remove(conn)
        self.stats["disconnects"] += 1

    def wait_for_client(self, timeout: float = 2.0) -> bool:
        """Wait until at least one client is connected."""
        deadline = time.monotonic() + timeout
        while True:
            self._accept()
            remaining = deadline - time.monotonic()
            if self.clients or remaining <= 0:
                return bool(self.clients)
            _wait_fds([self.sock.fileno()], remaining)

    def _send(self, data: bytes) -> bool:
        self._accept()
        sent = False
        for conn in list(self.clients):
            try:
                _send_all(conn.sock, data, self.write_timeout)
                sent = True
            except OSError as exc:
                self._error("send", exc)
                self._remove(conn)
        return sent

    def _drain(self) -> list[str]:
        self._accept()
        lines: list[str] = []
        for conn in list(self.clients):
            got, alive = _read_conn(conn)
            lines += got
            if not alive:
                self._remove(conn)
        return lines

    def _wait(self, timeout: float) -> None:
        _wait_fds([self.sock.fileno()] + [c.sock.fileno() for c in self.clients], timeout)

    def _close(self) -> None:
        for conn in self.clients:
            conn.sock.close()
        self.clients.clear()
        self.sock.close()


# --------------------------------------------------------------------------------------------------------
# Serial (pyserial) and pty
# --------------------------------------------------------------------------------------------------------


class SerialPort(NmeaPort):
    """``serial:DEVICE[:BAUD]`` through pyserial (``serial_for_url``: device paths and pyserial URLs)."""

    kind = "serial"

    def __init__(self, device: str, baud: int = DEFAULT_BAUD, max_line: int = DEFAULT_MAX_LINE,
                 write_timeout: float = 1.0) -> None:
        super().__init__(max_line)
        import serial  # pyserial

        self.device, self.baud = device, baud
        try:
            self.ser = serial.serial_for_url(device, baudrate=baud, timeout=0, write_timeout=write_timeout)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise ConnectionError(f"cannot open serial port {device}: {exc}") from exc
        self._asm = LineAssembler(self.stats, max_line)
        try:
            self._fd: int | None = int(self.ser.fileno())
        except Exception:
            self._fd = None

    def describe(self) -> str:
        return f"serial:{self.device}:{self.baud}"

    def _send(self, data: bytes) -> bool:
        try:
            self.ser.write(data)
            return True
        except Exception as exc:  # serial.SerialException, SerialTimeoutException, OSError
            self._error("send", exc)
            return False

    def _drain(self) -> list[str]:
        lines: list[str] = []
        try:
            while True:
                n = self.ser.in_waiting
                if not n:
                    break
                lines += self._asm.feed(self.ser.read(n))
        except Exception as exc:
            self._error("recv", exc)
        return lines

    def _wait(self, timeout: float) -> None:
        if self._fd is None:
            time.sleep(min(timeout, 0.01))
        else:
            _wait_fds([self._fd], timeout)

    def _close(self) -> None:
        try:
            self.ser.close()
        except Exception:  # pragma: no cover
            pass


def _open_pty() -> tuple[int, int, str]:
    """A raw pseudo-terminal: (master fd, slave fd, slave path). POSIX only."""
    import tty  # termios: not on Windows, so imported only here

    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


class PtyPort(NmeaPort):
    """``pty``: holds the master side of a new raw pseudo-terminal; another program opens `device`."""

    kind = "pty"

    def __init__(self, max_line: int = DEFAULT_MAX_LINE, write_timeout: float = 1.0) -> None:
        super().__init__(max_line)
        self._master, self._slave, self.device = _open_pty()
        self.write_timeout = write_timeout
        self._asm = LineAssembler(self.stats, max_line)

    @property
    def names(self) -> tuple[str, str]:
        """Both ends: this port's master (``/dev/ptmx``) and the slave device the other side opens."""
        return "/dev/ptmx", self.device

    def describe(self) -> str:
        return f"pty:{self.device}"

    def peer_spec(self) -> str:
        return f"serial:{self.device}"

    def _send(self, data: bytes) -> bool:
        view = memoryview(data)
        deadline = time.monotonic() + self.write_timeout
        try:
            while view:
                try:
                    view = view[os.write(self._master, view):]
                except BlockingIOError:
                    if time.monotonic() >= deadline:
                        raise TimeoutError("pty write timed out") from None
                    select.select([], [self._master], [], 0.01)
            return True
        except OSError as exc:
            self._error("send", exc)
            return False

    def _drain(self) -> list[str]:
        lines: list[str] = []
        while True:
            try:
                data = os.read(self._master, 65536)
            except BlockingIOError:
                break
            except OSError:  # EIO: nobody holds the slave side
                break
            if not data:
                break
            lines += self._asm.feed(data)
        return lines

    def _wait(self, timeout: float) -> None:
        _wait_fds([self._master], timeout)

    def _close(self) -> None:
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:  # pragma: no cover
                pass


# --------------------------------------------------------------------------------------------------------
# Zenoh
# --------------------------------------------------------------------------------------------------------


class ZenohPort(NmeaPort):
    """``zenoh[:ENDPOINT]``: one sample per line (with its CR LF) on ``<prefix>/<name>``; own lines are
    not received back. Session options as `bus.transports.zenoh_config.open_session`."""

    kind = "zenoh"

    def __init__(self, name: str = DEFAULT_ZENOH_NAME, *, endpoint: str | None = None, mode: str = "auto",
                 listen: str | list[str] | None = None, connect: str | list[str] | None = None,
                 config: str | None = None, key_prefix: str = DEFAULT_ZENOH_PREFIX,
                 connect_timeout: float = 3.0, max_line: int = DEFAULT_MAX_LINE) -> None:
        super().__init__(max_line)
        import zenoh

        from bus.transports.zenoh_config import check_key_chunk, check_key_prefix, open_session

        self.name = check_key_chunk(name, "NMEA port name")
        self.key = f"{check_key_prefix(key_prefix)}/{self.name}"
        self._session, self.link = open_session(mode, listen, connect, config, connect_timeout, endpoint)
        self._queue: queue.Queue[bytes] = queue.Queue()
        try:
            self._pub = self._session.declare_publisher(
                self.key, congestion_control=zenoh.CongestionControl.BLOCK,
                allowed_destination=zenoh.Locality.REMOTE)
            self._sub = self._session.declare_subscriber(
                self.key, lambda s: self._queue.put(s.payload.to_bytes()),
                allowed_origin=zenoh.Locality.REMOTE)
        except Exception as exc:  # zenoh.ZError
            self._session.close()
            raise ConnectionError(f"zenoh declaration on {self.key} failed: {exc}") from exc

    def describe(self) -> str:
        return f"zenoh:{self.key} ({self.link.describe()})"

    def peer_spec(self) -> str:
        eps = self.link.listen or self.link.connect
        return f"zenoh:{eps[0]}" if eps else "zenoh"

    def wait_for_receivers(self, timeout: float = 2.0) -> bool:
        """Wait until another port subscribes to this key (see `ZenohBus.wait_for_receivers`)."""
        deadline = time.monotonic() + timeout
        while True:
            status: Any = self._pub.matching_status
            if bool(getattr(status, "matching", status)):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.005)

    def _send(self, data: bytes) -> bool:
        try:
            self._pub.put(data)
            return True
        except Exception as exc:  # zenoh.ZError
            self._error("send", exc)
            return False

    def _feed(self, data: bytes) -> list[str]:
        return LineAssembler(self.stats, self.max_line).feed(data, end_of_record=True)

    def _drain(self) -> list[str]:
        lines: list[str] = []
        while True:
            try:
                data = self._queue.get_nowait()
            except queue.Empty:
                return lines
            lines += self._feed(data)

    def _wait(self, timeout: float) -> None:
        try:
            data = self._queue.get(timeout=timeout)
        except queue.Empty:
            return
        # Put it back in front of anything that arrived since: order is kept because only this thread
        # takes from the queue.
        with self._queue.mutex:
            self._queue.queue.appendleft(data)

    def _close(self) -> None:
        for entity in (self._sub, self._pub):
            try:
                entity.undeclare()
            except Exception:  # pragma: no cover
                pass
        try:
            self._session.close()
        except Exception:  # pragma: no cover
            pass


# --------------------------------------------------------------------------------------------------------
# In-process
# --------------------------------------------------------------------------------------------------------

_LOCAL: dict[str, list[LocalPort]] = {}


class LocalPort(NmeaPort):
    """``local:NAME``: in-process, deterministic, no threads. Lines still go through bytes and the line
    assembler, exactly as on a wire."""

    kind = "local"

    def __init__(self, name: str, max_line: int = DEFAULT_MAX_LINE) -> None:
        super().__init__(max_line)
        self.name = name
        self._inbox: deque[bytes] = deque()
        self._asm = LineAssembler(self.stats, max_line)
        _LOCAL.setdefault(name, []).append(self)

    def describe(self) -> str:
        return f"local:{self.name}"

    def peer_spec(self) -> str:
        return f"local:{self.name}"

    def _send(self, data: bytes) -> bool:
        others = [p for p in _LOCAL.get(self.name, []) if p is not self]
        for port in others:
            port._inbox.append(data)
        return bool(others)

    def send_bytes(self, data: bytes) -> None:
        """Raw bytes to the other ports of this name (for tests of garbage and split lines)."""
        for port in _LOCAL.get(self.name, []):
            if port is not self:
                port._inbox.append(bytes(data))

    def _drain(self) -> list[str]:
        lines: list[str] = []
        while self._inbox:
            lines += self._asm.feed(self._inbox.popleft())
        return lines

    def _wait(self, timeout: float) -> None:
        """Nothing else can fill the inbox while this thread waits: never waits."""

    def recv_lines(self, timeout: float = 0.0) -> list[str]:
        if self._closed:
            raise PortClosedError(f"{self.describe()} is closed")
        return self._drain()

    def _close(self) -> None:
        ports = _LOCAL.get(self.name, [])
        if self in ports:
            ports.remove(self)
        if not ports:
            _LOCAL.pop(self.name, None)


# --------------------------------------------------------------------------------------------------------
# Specs
# --------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NmeaSpec:
    """A parsed port spec (see the module docstring)."""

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
