"""Exact stuffed CAN frame lengths and bus load; the bench script on a candump log."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import can
import pytest

from bus.busload import (
    bus_load,
    crc15,
    frame_bits,
    frame_length_bits,
    message_bits,
    stuff_bit_count,
    unstuffed_length_bits,
    worst_case_bits,
)

ROOT = Path(__file__).resolve().parents[2]


def stuff(bits: list[int]) -> list[int]:
    """Reference stuffing written the other way round: insert, then check by destuffing."""
    out: list[int] = []
    for b in bits:
        out.append(b)
        if len(out) >= 5 and len(set(out[-5:])) == 1:
            out.append(1 - b)
    return out


def destuff(bits: list[int]) -> list[int]:
    out: list[int] = []
    run, last, skip = 0, -1, False
    for b in bits:
        if skip:
            assert b != last, "stuff bit of the wrong value"
            skip, last, run = False, b, 1
            continue
        out.append(b)
        run = run + 1 if b == last else 1
        last = b
        if run == 5:
            skip = True
    return out


def test_all_dominant_standard_frame():
    # SOF, id 0, RTR, IDE, r0, DLC 0 and a zero CRC: 34 zeros, a stuff bit after every 5 -> 6.
    bits = frame_bits(0, b"", is_extended=False)
    assert bits == [0] * 34
    assert stuff_bit_count(bits) == 6
    assert frame_length_bits(0, b"", is_extended=False) == 34 + 6 + 13


def test_alternating_runs_reach_the_worst_case_rate():
    # 0000011110000111100001111... : every stuff bit joins the next run, one per 4 bits after the first 5.
    bits = [0] * 5 + ([1] * 4 + [0] * 4) * 5
    assert stuff_bit_count(bits) == 1 + 10


def test_crc_residue_is_zero():
    rng = random.Random(7)
    for _ in range(50):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
        bits = frame_bits(rng.randrange(1 << 29), data)
        assert crc15(bits) == 0  # a message followed by its own CRC leaves no remainder


def test_random_frames_against_reference_stuffing_and_bounds():
    rng = random.Random(11)
    for _ in range(300):
        ext = rng.random() < 0.8
        n = rng.randrange(9)
        data = bytes(rng.choice((0x00, 0xFF, rng.randrange(256))) for _ in range(n))
        can_id = rng.randrange(1 << 29) if ext else rng.randrange(1 << 11)
        bits = frame_bits(can_id, data, is_extended=ext)
        assert len(bits) == (54 if ext else 34) + 8 * n
        stuffed = stuff(bits)
        assert destuff(stuffed) == bits
        assert all(len(set(stuffed[i:i + 6])) == 2 for i in range(len(stuffed) - 5))
        assert stuff_bit_count(bits) == len(stuffed) - len(bits)
        total = frame_length_bits(can_id, data, is_extended=ext)
        assert total == len(stuffed) + 13  # the integer fast path agrees with the bit-list reference
        assert unstuffed_length_bits(n, is_extended=ext) <= total <= worst_case_bits(n, is_extended=ext)


def test_fast_path_agrees_on_remote_frames_and_odd_dlc():
    rng = random.Random(5)
    for _ in range(200):
        ext = rng.random() < 0.5
        can_id = rng.randrange(1 << 29) if ext else rng.randrange(1 << 11)
        dlc = rng.randrange(16)
        bits = frame_bits(can_id, b"", is_extended=ext, is_remote=True, dlc=dlc)
        assert frame_length_bits(can_id, is_extended=ext, is_remote=True, dlc=dlc) == len(stuff(bits)) + 13


def test_known_lengths():
    assert unstuffed_length_bits(8) == 131 and worst_case_bits(8) == 160
    assert unstuffed_length_bits(8, is_extended=False) == 111 and worst_case_bits(8, is_extended=False) == 135
    assert frame_length_bits(0x09F10D23, bytes(8), include_ifs=False) == frame_length_bits(
        0x09F10D23, bytes(8)) - 3


def test_remote_and_bad_frames():
    remote = can.Message(arbitration_id=0x18EA00FE, is_remote_frame=True, dlc=3)
    assert message_bits(remote) == frame_length_bits(0x18EA00FE, is_remote=True, dlc=3)
    with pytest.raises(ValueError):
        frame_length_bits(1 << 29, b"")
    with pytest.raises(ValueError):
        frame_length_bits(0x800, b"", is_extended=False)
    with pytest.raises(ValueError):
        frame_length_bits(1, bytes(9))
    with pytest.raises(ValueError):
        message_bits(can.Message(arbitration_id=1, is_fd=True, data=bytes(12)))


def test_bus_load_of_a_periodic_frame():
    msgs = [can.Message(timestamp=0.1 * k, arbitration_id=0x09F10D23, data=bytes(8)) for k in range(11)]
    load = bus_load(msgs, duration=1.1)
    per = frame_length_bits(0x09F10D23, bytes(8))
    assert load.frames == 11 and load.bits == 11 * per
    assert load.bits_per_second == pytest.approx(11 * per / 1.1)
    assert load.load == pytest.approx(10 * per / 250_000)
    assert bus_load(msgs).seconds == pytest.approx(1.0)
    mixed = [*msgs, can.Message(arbitration_id=1, is_error_frame=True)]
    assert bus_load(mixed).skipped == 1
    with pytest.raises(ValueError):
        bus_load(msgs, bitrate=0)


def test_bench_script_on_a_candump_log(tmp_path: Path):
    log = tmp_path / "run.log"
    log.write_text("".join(f"({1700000000 + 0.1 * k:.6f}) vcan0 09F10D23#0000000000000000\n"
                           for k in range(11)))
    script = str(ROOT / "bench" / "bench_busload.py")
    out = subprocess.run([sys.executable, script, str(log), "--json"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["frames"] == 11 and d["bits"] == 11 * frame_length_bits(0x09F10D23, bytes(8))
    assert d["load_percent"] == pytest.approx(100 * d["bits"] / d["seconds"] / 250_000)
    bad = subprocess.run([sys.executable, script, str(tmp_path / "nope.log")],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
