"""Exact CAN frame lengths on the wire (bit stuffing included) and the bus load they make.

A classic CAN data frame, as ISO 11898-1 draws it, MSB first::

    extended (29-bit, NMEA 2000):
      SOF(1)=0 | ID[28:18](11) | SRR(1)=1 | IDE(1)=1 | ID[17:0](18) | RTR(1) | r1(1)=0 | r0(1)=0 | DLC(4)
      | DATA(8n) | CRC(15)                              <- 54 + 8n bits, subject to stuffing
      | CRC delimiter(1) | ACK slot(1) | ACK delimiter(1) | EOF(7) | intermission(3)   <- 13 fixed bits
    standard (11-bit):
      SOF | ID(11) | RTR | IDE=0 | r0=0 | DLC(4) | DATA | CRC(15)   <- 34 + 8n stuffed bits, then 13

Stuffing: after five equal bits in a row the transmitter inserts one of the other value; the stuff bit
itself starts the next run. It applies from SOF to the end of the CRC. The CRC is CRC-15 (polynomial
0x4599) over the unstuffed bits from SOF to the end of the data field.

So an 8-byte extended frame is 131 bits without stuffing and at most 160 with it (the common worst-case
formula ``8n + 67 + floor((54 + 8n - 1) / 4)``); this module computes the exact number for each frame. The
3-bit intermission is counted (``include_ifs``), since the next frame cannot start before it ends.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Protocol

NMEA2000_BITRATE = 250_000
CRC15_POLY = 0x4599
FIXED_TAIL_BITS = 10  # CRC delimiter, ACK slot, ACK delimiter, EOF(7)
IFS_BITS = 3

__all__ = [
    "NMEA2000_BITRATE",
    "BusLoad",
    "LoadMeter",
    "bus_load",
    "crc15",
    "frame_bits",
    "frame_length_bits",
    "message_bits",
    "stuff_bit_count",
    "unstuffed_length_bits",
    "worst_case_bits",
]


class FrameLike(Protocol):
    """What `message_bits` needs from a frame (a `can.Message` has it)."""

    arbitration_id: int
    is_extended_id: bool
    is_remote_frame: bool
    is_error_frame: bool
    is_fd: bool
    dlc: int
    data: bytearray
    timestamp: float


def _push(bits: list[int], value: int, width: int) -> None:
    for i in range(width - 1, -1, -1):
        bits.append((value >> i) & 1)


def crc15(bits: Iterable[int]) -> int:
    """The CAN CRC-15 of a bit sequence (MSB-first bits, as sent)."""
    crc = 0
    for bit in bits:
        nxt = bit ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= CRC15_POLY
    return crc


def frame_bits(arbitration_id: int, data: bytes = b"", *, is_extended: bool = True, is_remote: bool = False,
               dlc: int | None = None) -> list[int]:
    """The unstuffed bits from SOF to the end of the CRC (the part that is stuffed)."""
    if dlc is None:
        dlc = len(data)
    if not 0 <= dlc <= 15:
        raise ValueError(f"DLC {dlc} out of range 0..15")
    if not is_remote and len(data) > 8:
        raise ValueError(f"classic CAN carries at most 8 data bytes, got {len(data)}")
    if is_remote:
        data = b""
    bits: list[int] = [0]  # SOF
    if is_extended:
        if not 0 <= arbitration_id < 1 << 29:
            raise ValueError(f"29-bit identifier out of range: 0x{arbitration_id:X}")
        _push(bits, arbitration_id >> 18, 11)
        bits += [1, 1]  # SRR, IDE
        _push(bits, arbitration_id & 0x3FFFF, 18)
        bits += [1 if is_remote else 0, 0, 0]  # RTR, r1, r0
    else:
        if not 0 <= arbitration_id < 1 << 11:
            raise ValueError(f"11-bit identifier out of range: 0x{arbitration_id:X}")
        _push(bits, arbitration_id, 11)
        bits += [1 if is_remote else 0, 0, 0]  # RTR, IDE, r0
    _push(bits, dlc, 4)
    for byte in data:
        _push(bits, byte, 8)
    _push(bits, crc15(bits), 15)
    return bits


def stuff_bit_count(bits: Iterable[int]) -> int:
    """How many stuff bits a transmitter inserts into `bits`."""
    count = 0
    run = 0
    last = -1
    for bit in bits:
        if bit == last:
            run += 1
        else:
            last, run = bit, 1
        if run == 5:
            count += 1
            last, run = 1 - bit, 1  # the stuff bit, of the other value, starts the next run
    return count


def _crc15_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = 0
        for i in range(7, -1, -1):
            nxt = ((byte >> i) & 1) ^ ((crc >> 14) & 1)
            crc = (crc << 1) & 0x7FFF
            if nxt:
                crc ^= CRC15_POLY
        table.append(crc)
    return table


_CRC_TABLE = _crc15_table()


def _crc15_int(value: int, nbits: int) -> int:
    """CRC-15 of the `nbits`-bit number `value` (MSB first). Leading zero bits leave a zero-initialised
    CRC unchanged, so the value is processed as whole bytes."""
    crc = 0
    for byte in value.to_bytes((nbits + 7) // 8, "big"):
        crc = ((crc << 8) & 0x7FFF) ^ _CRC_TABLE[((crc >> 7) ^ byte) & 0xFF]
    return crc


def _stuff_step(state: int, bit: int) -> tuple[int, int]:
    """One bit through the stuffing state machine; state = last bit * 6 + run length (0 = nothing yet)."""
    last, run = divmod(state, 6)
    run = run + 1 if (run and bit == last) else 1
    if run == 5:
        return (1 - bit) * 6 + 1, 1  # the stuff bit starts the next run
    return bit * 6 + run, 0


def _stuff_table() -> list[tuple[int, int]]:
    table: list[tuple[int, int]] = []
    for state in range(12):
        for byte in range(256):
            st, count = state, 0
            for i in range(7, -1, -1):
                st, c = _stuff_step(st, (byte >> i) & 1)
                count += c
            table.append((st, count))
    return table


_STUFF_TABLE = _stuff_table()


def _stuff_count_int(value: int, nbits: int) -> int:
    """Stuff bits of the `nbits`-bit number `value` (MSB first): the first nbits % 8 bits one by one,
    then a table lookup per byte."""
    lead = nbits % 8
    state, count = 0, 0
    for i in range(nbits - 1, nbits - 1 - lead, -1):
        state, c = _stuff_step(state, (value >> i) & 1)
        count += c
    for byte in (value & ((1 << (nbits - lead)) - 1)).to_bytes((nbits - lead) // 8, "big"):
        state, c = _STUFF_TABLE[state * 256 + byte]
        count += c
    return count


def frame_length_bits(arbitration_id: int, data: bytes = b"", *, is_extended: bool = True,
                      is_remote: bool = False, dlc: int | None = None, include_ifs: bool = True) -> int:
    """The exact length of one frame on the wire, in bits, stuff bits included.

    Same result as ``len(frame_bits(...)) + stuff_bit_count(frame_bits(...))`` plus the fixed tail, built
    with integers instead of bit lists (about ten times faster; the tests check they agree).
    """
    if dlc is None:
        dlc = len(data)
    if not 0 <= dlc <= 15:
        raise ValueError(f"DLC {dlc} out of range 0..15")
    if is_remote:
        data = b""
    elif len(data) > 8:
        raise ValueError(f"classic CAN carries at most 8 data bytes, got {len(data)}")
    rtr = 1 if is_remote else 0
    if is_extended:
        if not 0 <= arbitration_id < 1 << 29:
            raise ValueError(f"29-bit identifier out of range: 0x{arbitration_id:X}")
        # SOF(0) ID_A(11) SRR(1) IDE(1) ID_B(18) RTR r1 r0 DLC(4): 39 bits
        head = ((arbitration_id >> 18) << 27) | (0b11 << 25) | ((arbitration_id & 0x3FFFF) << 7)
        head |= (rtr << 6) | dlc
        nhead = 39
    else:
        if not 0 <= arbitration_id < 1 << 11:
            raise ValueError(f"11-bit identifier out of range: 0x{arbitration_id:X}")
        # SOF(0) ID(11) RTR IDE(0) r0(0) DLC(4): 19 bits
        head = (arbitration_id << 7) | (rtr << 6) | dlc
        nhead = 19
    n = nhead + 8 * len(data)
    value = (head << (8 * len(data))) | int.from_bytes(data, "big")
    value = (value << 15) | _crc15_int(value, n)
    n += 15
    stuffed = _stuff_count_int(value, n)
    return n + stuffed + FIXED_TAIL_BITS + (IFS_BITS if include_ifs else 0)


def unstuffed_length_bits(n_data: int, *, is_extended: bool = True, include_ifs: bool = True) -> int:
    """A data frame's length without any stuff bits (the lower bound)."""
    head = 54 if is_extended else 34
    return head + 8 * n_data + FIXED_TAIL_BITS + (IFS_BITS if include_ifs else 0)


def worst_case_bits(n_data: int, *, is_extended: bool = True, include_ifs: bool = True) -> int:
    """The usual worst-case bound: the unstuffed length plus floor((stuffed region - 1) / 4)."""
    region = (54 if is_extended else 34) + 8 * n_data
    return unstuffed_length_bits(n_data, is_extended=is_extended, include_ifs=include_ifs) + (region - 1) // 4


def message_bits(msg: FrameLike, include_ifs: bool = True) -> int:
    """`frame_length_bits` for a `can.Message` (classic CAN data and remote frames only)."""
    if msg.is_fd:
        raise ValueError("CAN FD frames are not supported (NMEA 2000 is classic CAN)")
    if msg.is_error_frame:
        raise ValueError("error frames have no defined length")
    data = b"" if msg.is_remote_frame else bytes(msg.data)
    return frame_length_bits(msg.arbitration_id, data, is_extended=msg.is_extended_id,
                             is_remote=msg.is_remote_frame, dlc=msg.dlc, include_ifs=include_ifs)


@dataclass
class BusLoad:
    """Frames, bits and time of a traffic sample, and the load they put on a bus of `bitrate`."""

    bitrate: int
    frames: int = 0
    bits: int = 0
    unstuffed_bits: int = 0
    worst_case_bits: int = 0
    skipped: int = 0  # FD and error frames
    seconds: float = 0.0
    per_id: dict[int, tuple[int, int]] = field(default_factory=dict)  # id -> (frames, bits)

    @property
    def bits_per_second(self) -> float:
        return self.bits / self.seconds if self.seconds > 0 else float("nan")

    @property
    def load(self) -> float:
        """Fraction of the bus time taken (0.01 = 1 %)."""
        return self.bits_per_second / self.bitrate

    @property
    def stuff_bits(self) -> int:
        return self.bits - self.unstuffed_bits

    def as_dict(self) -> dict[str, float | int]:
        return {
            "bitrate": self.bitrate, "frames": self.frames, "seconds": self.seconds, "bits": self.bits,
            "stuff_bits": self.stuff_bits, "unstuffed_bits": self.unstuffed_bits,
            "worst_case_bits": self.worst_case_bits, "skipped": self.skipped,
            "bits_per_second": self.bits_per_second, "load_percent": 100.0 * self.load,
            "frames_per_second": self.frames / self.seconds if self.seconds > 0 else float("nan"),
        }


def bus_load(messages: Iterable[FrameLike], bitrate: int = NMEA2000_BITRATE,
             duration: float | None = None) -> BusLoad:
    """The load of a list of frames (e.g. a candump log) on a classic CAN bus of `bitrate` bit/s.

    `duration` is the time the frames span; by default the time from the first to the last timestamp.
    FD and error frames are skipped and counted.
    """
    if bitrate <= 0:
        raise ValueError("bitrate must be positive")
    out = BusLoad(bitrate=bitrate)
    memo: dict[tuple[int, bool, bool, int, bytes], int] = {}
    first: float | None = None
    last: float | None = None
    for msg in messages:
        if msg.is_fd or msg.is_error_frame:
            out.skipped += 1
            continue
        n_data = 0 if msg.is_remote_frame else len(msg.data)
        key = (msg.arbitration_id, bool(msg.is_extended_id), bool(msg.is_remote_frame), int(msg.dlc),
               bytes(msg.data) if n_data else b"")
        n = memo.get(key, -1)
        if n < 0:
            n = memo[key] = message_bits(msg)
        out.frames += 1
        out.bits += n
        out.unstuffed_bits += unstuffed_length_bits(n_data, is_extended=msg.is_extended_id)
        out.worst_case_bits += worst_case_bits(n_data, is_extended=msg.is_extended_id)
        frames, bits = out.per_id.get(msg.arbitration_id, (0, 0))
        out.per_id[msg.arbitration_id] = (frames + 1, bits + n)
        ts = float(msg.timestamp)
        first = ts if first is None else min(first, ts)
        last = ts if last is None else max(last, ts)
    if duration is not None:
        if duration <= 0:
            raise ValueError("duration must be positive")
        out.seconds = float(duration)
    elif first is not None and last is not None:
        out.seconds = last - first
    return out


class LoadMeter:
    """Counts frames and their exact lengths as they pass (`on_message_received`, as a python-can
    `Listener` or an `N2kNode` listener): live bus-load figures, e.g. the console's. FD and error frames
    are skipped. Lengths are remembered per (identifier, data), at most `memo_size` of them."""

    def __init__(self, memo_size: int = 4096) -> None:
        self.frames = 0
        self.bits = 0
        self.memo_size = memo_size
        self._memo: dict[tuple[int, bool, bool, int, bytes], int] = {}

    def on_message_received(self, msg: FrameLike) -> None:
        if msg.is_fd or msg.is_error_frame:
            return
        key = (msg.arbitration_id, bool(msg.is_extended_id), bool(msg.is_remote_frame), int(msg.dlc),
               b"" if msg.is_remote_frame else bytes(msg.data))
        n = self._memo.get(key, -1)
        if n < 0:
            if len(self._memo) >= self.memo_size:
                self._memo.clear()
            n = self._memo[key] = message_bits(msg)
        self.frames += 1
        self.bits += n
