"""Inputs the property tests and the fuzz campaign found, kept as exact regression cases.

Each must be dropped and counted (or parsed) without an exception, and nothing out of range may reach the
firmware core. Found on 2026-12-13 (docs/hil.md, "Findings").
"""

from __future__ import annotations

import pytest

from bus import nmea0183 as n
from bus.n2k.fastpacket import Reassembler, split_frames
from hil_tests.hostile import N0183Target


def _line(body: str) -> bytes:
    return f"${body}*{n.checksum(body):02X}\r\n".encode()


# firmware/hal/wire.py: a finite number whose product with the unit factor overflows to inf, or "inf" for
# a speed, makes round() raise OverflowError inside the HAL's NMEA 0183 driver (the node's receive loop).
@pytest.mark.parametrize("body", [
    "HEVHW,,T,,M,inf,N,,K",  # stw_from_knots(inf): `inf >= 0` passes, round(inf) raises
    "HEVHW,,T,,M,,N,1e308,K",  # km/h -> kn -> 0.01 m/s overflows
    "HEROT,1e308,A",  # rot_from_deg_per_min: finite input, infinite product
    "AGRSA,1e308,A,,V",  # rudder_from_deg
    "IIHTC,V,,,H,R,1e308,,,,,,,T",  # HTC rudder limit through rudder_from_deg
])
def test_hal_n0183_huge_numbers_are_dropped_not_raised(body):
    target = N0183Target()
    assert target(_line(body)) == []
    assert target.latch.counters()["dropped_total"] >= 1


def test_fast_packet_short_first_frame_is_not_delivered_misaligned():
    # bus/n2k/fastpacket.py: a frame 0 cut to 2 bytes (sequence/counter, length 7) followed by the real
    # frame 1 was accepted; the reassembler then delivered frame 1's bytes as the whole 7-byte payload.
    payload = bytes(7)
    f0, f1 = split_frames(payload, 0)
    r = Reassembler()
    assert r.push(0, 126996, f0[:2], 0.0) is None
    out = r.push(0, 126996, f1, 0.01)
    assert out is None or out == payload, f"delivered {out.hex()} for a message sent as {payload.hex()}"
