"""NMEA 2000 fast-packet transport: up to 223 bytes in up to 32 CAN frames of one PGN.

Frame 0: byte 0 = sequence (bits 7-5) | frame counter 0 (bits 4-0), byte 1 = total length, bytes 2-7 =
payload 0-5. Frame n >= 1: byte 0 = sequence | n, bytes 1-7 = payload 6 + 7(n-1) ... The last frame is
padded with 0xFF to 8 bytes.

`FastPacketSender` keeps a 3-bit sequence counter per PGN (one sender per source address).
`Reassembler` joins frames per (source, PGN). It is strict: frames must arrive in order; a gap, a frame of
another sequence, a changed duplicate or a timeout discards the message being assembled, and every
discarded frame or message is counted by reason in `counters`. An identical repeated frame is dropped and
counted, and the message goes on. Nothing incomplete or inconsistent is ever delivered.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["MAX_PAYLOAD", "FastPacketSender", "Reassembler", "split_frames"]

MAX_PAYLOAD = 223  #: 6 + 31 * 7


def split_frames(payload: bytes, seq: int) -> list[bytes]:
    """The 8-byte frames of one fast-packet message with sequence counter `seq` (0..7)."""
    n = len(payload)
    if n > MAX_PAYLOAD:
        raise ValueError(f"fast-packet payload of {n} bytes exceeds {MAX_PAYLOAD}")
    if not 0 <= seq <= 7:
        raise ValueError(f"sequence counter {seq} outside 0..7")
    s = seq << 5
    frames = [bytes((s, n)) + payload[:6]]
    pos = 6
    counter = 1
    while pos < n:
        frames.append(bytes((s | counter,)) + payload[pos : pos + 7])
        pos += 7
        counter += 1
    last = frames[-1]
    if len(last) < 8:
        frames[-1] = last + b"\xff" * (8 - len(last))
    return frames


class FastPacketSender:
    """Splits payloads into frames; one 3-bit sequence counter per PGN, incremented per message."""

    def __init__(self) -> None:
        self._seq: dict[int, int] = {}

    def frames(self, pgn: int, payload: bytes) -> list[bytes]:
        seq = self._seq.get(pgn, 0)
        self._seq[pgn] = (seq + 1) & 7
        return split_frames(payload, seq)


@dataclass
class _Partial:
    seq: int
    length: int
    nframes: int
    next_frame: int
    t_last: float
    chunks: list[bytes] = field(default_factory=list)


REASONS = (
    "orphan",  # a frame n >= 1 with no message in progress (frame 0 missed or message already discarded)
    "missing",  # a gap in the frame counters: the message is discarded
    "duplicate",  # an identical repeat of a frame already received: dropped, message continues
    "out_of_order",  # a frame counter already passed with other data, or another sequence: message discarded
    "timeout",  # the next frame came too late (or `expire` found a stale message): discarded
    "restarted",  # a new frame 0 while a message was in progress: the old one is discarded
    "bad_length",  # frame 0 with a length above 223, or a frame (not the last) shorter than 8 bytes
)


class Reassembler:
    """Per-(source, PGN) fast-packet reassembly with a timeout (seconds, on the caller's clock)."""

    def __init__(self, timeout: float = 0.75) -> None:
        self.timeout = timeout
        self._partial: dict[tuple[int, int], _Partial] = {}
        self.counters: dict[str, int] = {"delivered": 0, **{r: 0 for r in REASONS}}

    def _drop(self, key: tuple[int, int], reason: str) -> None:
        self._partial.pop(key, None)
        self.counters[reason] += 1

    def push(self, src: int, pgn: int, data: bytes, now: float) -> bytes | None:
        """Feed one frame; returns the whole payload when its last frame arrives, else None."""
        if len(data) < 1:
            self.counters["bad_length"] += 1
            return None
        key = (src, pgn)
        seq = data[0] >> 5
        counter = data[0] & 0x1F
        part = self._partial.get(key)
        if part is not None and now - part.t_last > self.timeout:
            self._drop(key, "timeout")
            part = None
        if counter == 0:
            if part is not None:
                if (
                    part.seq == seq
                    and len(data) >= 2
                    and data[1] == part.length
                    and data[2:8] == part.chunks[0]
                ):
                    self.counters["duplicate"] += 1  # the same frame 0 again
                    part.t_last = now
                    return None
                self._drop(key, "restarted")
            if len(data) < 2 or data[1] > MAX_PAYLOAD:
                self.counters["bad_length"] += 1
                return None
            length = data[1]
            nframes = 1 if length <= 6 else 1 + (length - 6 + 6) // 7
            chunk = bytes(data[2:8])
            if nframes == 1:
                if len(chunk) < length:
                    self.counters["bad_length"] += 1
                    return None
                self.counters["delivered"] += 1
                return chunk[:length]
            if len(chunk) < 6:  # a frame 0 that others follow carries all six bytes, or the rest misaligns
                self.counters["bad_length"] += 1
                return None
            self._partial[key] = _Partial(seq, length, nframes, 1, now, [chunk])
            return None
        if part is None:
            self.counters["orphan"] += 1
            return None
        if seq != part.seq:
            self._drop(key, "out_of_order")
            self.counters["orphan"] += 1  # the frame itself belongs to no message in progress
            return None
        if counter < part.next_frame:
            if bytes(data[1:8]) == part.chunks[counter]:
                self.counters["duplicate"] += 1
                part.t_last = now
                return None
            self._drop(key, "out_of_order")
            return None
        if counter > part.next_frame:
            self._drop(key, "missing")
            return None
        if part.next_frame + 1 < part.nframes and len(data) < 8:
            self._drop(key, "bad_length")  # a short frame in the middle would shift every later byte
            return None
        part.chunks.append(bytes(data[1:8]))
        part.next_frame += 1
        part.t_last = now
        if part.next_frame < part.nframes:
            return None
        del self._partial[key]
        payload = b"".join(part.chunks)
        if len(payload) < part.length:
            self.counters["bad_length"] += 1
            return None
        self.counters["delivered"] += 1
        return payload[: part.length]

    def expire(self, now: float) -> int:
        """Discard messages whose last frame is older than the timeout; returns how many."""
        stale = [k for k, p in self._partial.items() if now - p.t_last > self.timeout]
        for k in stale:
            self._drop(k, "timeout")
        return len(stale)

    @property
    def in_progress(self) -> int:
        return len(self._partial)

    @property
    def discarded(self) -> int:
        """Messages and frames thrown away, all reasons except duplicates."""
        return sum(v for k, v in self.counters.items() if k not in ("delivered", "duplicate"))
