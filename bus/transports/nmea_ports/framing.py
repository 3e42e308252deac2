"""Line framing of the NMEA 0183 ports: `LineAssembler` (bytes in, whole lines out) and `encode_line` (a
sentence out as bytes with CR LF). Apart from `base.py` so that the compiled frame path (`bus/native.py`,
mypyc) builds them: every sentence of a stand tick goes through both."""

from __future__ import annotations

DEFAULT_MAX_LINE = 1024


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
