"""Frame lengths on the wire (stuff bits included) and the bus load."""

from __future__ import annotations

import can

from bus.n2k.busload import _crc15, _stuff_count, bus_load, frame_bits


def test_unstuffed_lengths():
    ext8 = can.Message(arbitration_id=0x09F11223, is_extended_id=True, data=bytes(8))
    std0 = can.Message(arbitration_id=0x123, is_extended_id=False, data=b"")
    assert frame_bits(ext8, stuffing=False) == 131
    assert frame_bits(std0, stuffing=False) == 47
    assert (
        frame_bits(can.Message(arbitration_id=0x18EAFF10, is_extended_id=True, data=bytes(3)), stuffing=False)
        == 91
    )


def test_stuffing_counts():
    assert _stuff_count([0] * 5) == 1
    assert _stuff_count([0] * 4 + [1] * 4) == 0
    assert _stuff_count([0] * 5 + [1] * 4) == 2  # the stuff bit (1) starts the next run of ones
    assert _stuff_count([0, 1] * 20) == 0
    # all-zero standard frame: 34 zero bits from SOF to CRC (the CRC of zeros is zero): 6 stuff bits
    assert _crc15([0] * 19) == 0
    assert frame_bits(can.Message(arbitration_id=0, is_extended_id=False, data=b"")) == 34 + 6 + 13


def test_stuffed_within_bounds():
    for data in (bytes(8), b"\xff" * 8, bytes.fromhex("012154FF7F4CFEFC"), bytes.fromhex("AAAAAAAAAAAAAAAA")):
        m = can.Message(arbitration_id=0x09F11223, is_extended_id=True, data=data)
        assert 131 <= frame_bits(m) <= 131 + 29


def test_bus_load():
    frames = [
        can.Message(timestamp=0.1 * k, arbitration_id=0x09F11223, is_extended_id=True, data=bytes(8))
        for k in range(11)
    ]
    load = bus_load(frames)
    assert load.frames == 11 and load.seconds == 1.0
    assert load.bits == 11 * frame_bits(frames[0])
    assert load.percent == 100.0 * load.bits / 250_000
    assert bus_load(frames, seconds=2.0).bits_per_second == load.bits / 2.0
