"""``local:NAME``: an in-process NMEA 0183 port (deterministic, no threads)."""

from __future__ import annotations

from collections import deque

from bus.transports.nmea_ports.base import (
    DEFAULT_MAX_LINE,
    LineAssembler,
    NmeaPort,
    PortClosedError,
    encode_line,
)

_LOCAL: dict[str, list[LocalPort]] = {}  # name -> the open ports of that name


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

    @staticmethod
    def count(name: str) -> int:
        """How many local ports of `name` are open (for a test that waits for its peer to open its own)."""
        return len(_LOCAL.get(name, ()))

    def describe(self) -> str:
        return f"local:{self.name}"

    def peer_spec(self) -> str:
        return f"local:{self.name}"

    def _send(self, data: bytes) -> bool:
        others = [p for p in _LOCAL.get(self.name, []) if p is not self]
        for port in others:
            port._inbox.append(data)
        return bool(others)

    def send_lines(self, lines: list[str]) -> None:
        """Several sentences in order, as one write of their bytes to each other port (what `send_line` for
        each would put there, in one piece: the receiver's line assembler splits it); the counters as
        `send_line`'s. A line that cannot be encoded raises after the lines before it were sent."""
        if self._closed:
            raise PortClosedError(f"{self.describe()} is closed")
        chunks: list[bytes] = []
        try:
            for line in lines:
                chunks.append(encode_line(line))
        finally:
            if chunks:
                data = b"".join(chunks)
                stats = self.stats
                if self._send(data):
                    stats["tx_lines"] += len(chunks)
                    stats["tx_bytes"] += len(data)
                else:
                    stats["tx_dropped"] += len(chunks)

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
