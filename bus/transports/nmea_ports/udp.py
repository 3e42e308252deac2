"""``udp`` (talker) and ``udp-listen`` (listener) NMEA 0183 ports: whole sentences per datagram."""

from __future__ import annotations

import errno
import socket
from collections import deque
from typing import Any

from bus.transports.nmea_ports.base import (
    DEFAULT_HOST,
    DEFAULT_MAX_LINE,
    DEFAULT_PORT,
    MAX_UDP_BATCH,
    MAX_UDP_PEERS,
    LineAssembler,
    NmeaPort,
    PortClosedError,
    _family,
    _fmt_host,
    _is_loopback,
    _wait_fds,
    encode_line,
)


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
