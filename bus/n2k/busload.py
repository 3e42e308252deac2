"""Bus load on a real CAN bus: the exact length of each frame in bits, stuff bits included.

A classic CAN frame is sent as: SOF, arbitration (11-bit: id, RTR; 29-bit: id A, SRR, IDE, id B, RTR),
control (IDE/r0 or r1 r0, DLC), data, CRC-15; these bits are stuffed (after five equal bits the sender
inserts one of the opposite value, which counts towards the next run). Then CRC delimiter, ACK slot, ACK
delimiter, 7 bits end of frame and 3 bits intermission, not stuffed. An 8-byte extended frame is 131 bits
unstuffed and at most 131 + 24 stuffed; at NMEA 2000's 250 kbit/s that is 0.52 to 0.62 ms.

`frame_bits(msg)` computes the stuffing of the actual identifier and data (with their CRC);
`bus_load(frames, seconds)` sums it: bits per second and the percentage of 250 kbit/s.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import can

__all__ = ["NMEA2000_BITRATE", "frame_bits", "BusLoad", "bus_load"]

NMEA2000_BITRATE = 250_000


def _bits(value: int, n: int) -> list[int]:
    return [(value >> (n - 1 - i)) & 1 for i in range(n)]


def _crc15(bits: list[int]) -> int:
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return crc


def _stuff_count(bits: list[int]) -> int:
    count = 0
    run = 0
    last = -1
    for b in bits:
        if b == last:
            run += 1
        else:
            last, run = b, 1
        if run == 5:
            count += 1
            last, run = 1 - b, 1  # the stuff bit starts a new run
    return count


def frame_bits(msg: can.Message, stuffing: bool = True) -> int:
    """Bits on the wire for one classic CAN frame, intermission included (CAN FD is not supported)."""
    if msg.is_fd:
        raise ValueError("CAN FD frames are not NMEA 2000")
    data = b"" if msg.is_remote_frame else bytes(msg.data)
    dlc = msg.dlc if msg.is_remote_frame else len(data)
    rtr = 1 if msg.is_remote_frame else 0
    arb = msg.arbitration_id
    if msg.is_extended_id:
        head = [0, *_bits(arb >> 18, 11), 1, 1, *_bits(arb & 0x3FFFF, 18), rtr, 0, 0]
    else:
        head = [0, *_bits(arb, 11), rtr, 0, 0]
    body = head + _bits(dlc, 4) + [b for byte in data for b in _bits(byte, 8)]
    stuffed_part = body + _bits(_crc15(body), 15)
    extra = _stuff_count(stuffed_part) if stuffing else 0
    return len(stuffed_part) + extra + 1 + 2 + 7 + 3


@dataclass(frozen=True)
class BusLoad:
    frames: int
    bits: int
    seconds: float
    bitrate: int

    @property
    def bits_per_second(self) -> float:
        return self.bits / self.seconds if self.seconds > 0 else 0.0

    @property
    def percent(self) -> float:
        return 100.0 * self.bits_per_second / self.bitrate

    def as_dict(self) -> dict[str, float | int]:
        return {
            "frames": self.frames,
            "bits": self.bits,
            "seconds": self.seconds,
            "bits_per_second": self.bits_per_second,
            "frames_per_second": self.frames / self.seconds if self.seconds > 0 else 0.0,
            "bitrate": self.bitrate,
            "percent": self.percent,
        }


def bus_load(
    frames: Iterable[can.Message], seconds: float | None = None, bitrate: int = NMEA2000_BITRATE
) -> BusLoad:
    """Load of `frames` over `seconds` (default: first to last timestamp) on a bus of `bitrate` bit/s."""
    n = 0
    bits = 0
    t0: float | None = None
    t1 = 0.0
    for m in frames:
        if m.is_error_frame or m.is_fd:
            continue
        n += 1
        bits += frame_bits(m)
        if t0 is None:
            t0 = m.timestamp
        t1 = m.timestamp
    if seconds is None:
        seconds = (t1 - t0) if t0 is not None else 0.0
    return BusLoad(n, bits, seconds, bitrate)
