"""``tcp`` (client, reconnecting) and ``tcp-server`` (any number of clients) NMEA 0183 ports."""

from __future__ import annotations

import select
import socket
import time

from bus.transports.nmea_ports.base import (
    DEFAULT_HOST,
    DEFAULT_MAX_LINE,
    DEFAULT_PORT,
    LineAssembler,
    NmeaPort,
    _family,
    _fmt_host,
    _wait_fds,
)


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
