"""Fast-packet sender and reassembler: order, interleaving, losses, duplicates, timeouts."""

from __future__ import annotations

import pytest

from bus.n2k.fastpacket import MAX_PAYLOAD, FastPacketSender, Reassembler, split_frames

PAYLOAD = bytes(range(21))  # 127237 size: 4 frames


def test_split_layout_and_padding():
    frames = split_frames(PAYLOAD, 3)
    assert [f[0] for f in frames] == [0x60, 0x61, 0x62, 0x63]
    assert frames[0][1] == 21 and frames[0][2:] == PAYLOAD[:6]
    assert frames[1][1:] == PAYLOAD[6:13]
    assert frames[3] == bytes([0x63]) + PAYLOAD[20:] + b"\xff" * 6
    assert all(len(f) == 8 for f in frames)
    assert len(split_frames(bytes(MAX_PAYLOAD), 0)) == 32
    assert len(split_frames(bytes(6), 0)) == 1
    with pytest.raises(ValueError):
        split_frames(bytes(MAX_PAYLOAD + 1), 0)


def test_sequence_counter_per_pgn_wraps():
    s = FastPacketSender()
    seqs = [s.frames(127237, PAYLOAD)[0][0] >> 5 for _ in range(10)]
    assert seqs == [0, 1, 2, 3, 4, 5, 6, 7, 0, 1]
    assert s.frames(126996, PAYLOAD)[0][0] >> 5 == 0  # independent per PGN


@pytest.mark.parametrize("n", [0, 1, 6, 7, 13, 14, 21, 134, MAX_PAYLOAD])
def test_roundtrip_sizes(n):
    r = Reassembler()
    payload = bytes((i * 7) & 0xFF for i in range(n))
    out = [r.push(5, 127237, f, 0.0) for f in split_frames(payload, 2)]
    assert out[-1] == payload and all(o is None for o in out[:-1])
    assert r.counters["delivered"] == 1 and r.discarded == 0 and r.in_progress == 0


def test_interleaved_senders_and_pgns():
    r = Reassembler()
    a = split_frames(bytes([1]) * 21, 1)
    b = split_frames(bytes([2]) * 21, 1)
    c = split_frames(bytes([3]) * 30, 4)
    got = []
    for fa, fb, fc in zip(a, b, c, strict=False):
        got += [r.push(10, 127237, fa, 0.0), r.push(11, 127237, fb, 0.0), r.push(10, 126996, fc, 0.0)]
    got += [r.push(10, 126996, fc, 0.0) for fc in c[len(a) :]]
    done = [g for g in got if g is not None]
    assert sorted(done) == sorted([bytes([1]) * 21, bytes([2]) * 21, bytes([3]) * 30])
    assert r.discarded == 0


def test_missing_frame_discards_and_is_never_delivered():
    r = Reassembler()
    f = split_frames(PAYLOAD, 0)
    assert [r.push(1, 127237, x, 0.0) for x in (f[0], f[1], f[3])] == [None, None, None]
    assert r.counters["missing"] == 1 and r.counters["delivered"] == 0
    # the next whole message goes through
    g = split_frames(PAYLOAD, 1)
    assert [r.push(1, 127237, x, 0.1) for x in g][-1] == PAYLOAD


def test_missing_first_frame_counts_orphans():
    r = Reassembler()
    f = split_frames(PAYLOAD, 0)
    assert all(r.push(1, 127237, x, 0.0) is None for x in f[1:])
    assert r.counters["orphan"] == 3 and r.counters["delivered"] == 0


def test_duplicate_frames_are_dropped_and_counted():
    r = Reassembler()
    f = split_frames(PAYLOAD, 0)
    seq = [f[0], f[0], f[1], f[1], f[2], f[3]]
    out = [r.push(1, 127237, x, 0.0) for x in seq]
    assert out[-1] == PAYLOAD and out.count(None) == 5
    assert r.counters["duplicate"] == 2 and r.counters["delivered"] == 1


def test_out_of_order_discards():
    r = Reassembler()
    f = split_frames(PAYLOAD, 0)
    out = [r.push(1, 127237, x, 0.0) for x in (f[0], f[2], f[1], f[3])]
    assert out == [None] * 4
    assert r.counters["delivered"] == 0 and r.counters["missing"] == 1
    # a changed frame with an already-seen counter
    r2 = Reassembler()
    r2.push(1, 127237, f[0], 0.0)
    r2.push(1, 127237, f[1], 0.0)
    bad = bytes([f[1][0]]) + bytes(7)
    assert r2.push(1, 127237, bad, 0.0) is None
    assert r2.counters["out_of_order"] == 1
    assert r2.push(1, 127237, f[2], 0.0) is None and r2.push(1, 127237, f[3], 0.0) is None


def test_other_sequence_mid_message_discards():
    r = Reassembler()
    f = split_frames(PAYLOAD, 0)
    g = split_frames(PAYLOAD, 1)
    assert [r.push(1, 127237, x, 0.0) for x in (f[0], f[1], g[2], f[2], f[3])] == [None] * 5
    assert r.counters["delivered"] == 0 and r.counters["out_of_order"] == 1


def test_restart_with_new_frame0():
    r = Reassembler()
    f = split_frames(PAYLOAD, 0)
    g = split_frames(PAYLOAD[::-1], 1)
    r.push(1, 127237, f[0], 0.0)
    r.push(1, 127237, f[1], 0.0)
    out = [r.push(1, 127237, x, 0.0) for x in g]
    assert out[-1] == PAYLOAD[::-1]
    assert r.counters["restarted"] == 1 and r.counters["delivered"] == 1


def test_timeout():
    r = Reassembler(timeout=0.5)
    f = split_frames(PAYLOAD, 0)
    r.push(1, 127237, f[0], 0.0)
    r.push(1, 127237, f[1], 0.1)
    assert r.push(1, 127237, f[2], 0.7) is None
    assert r.counters["timeout"] == 1
    assert r.push(1, 127237, f[3], 0.7) is None and r.counters["orphan"] == 2  # f[2] and f[3]
    r.push(2, 127237, f[0], 1.0)
    assert r.expire(1.2) == 0 and r.expire(1.6) == 1 and r.in_progress == 0


def test_bad_lengths():
    r = Reassembler()
    assert r.push(1, 127237, b"", 0.0) is None
    assert r.push(1, 127237, bytes([0x00, 250, 1, 2, 3, 4, 5, 6]), 0.0) is None
    assert r.push(1, 127237, bytes([0x00, 5, 1]), 0.0) is None  # single frame shorter than its length
    assert r.counters["bad_length"] == 3 and r.counters["delivered"] == 0


def test_short_frames_before_the_last_are_discarded_never_misaligned():
    """A frame 0 or a middle frame with DLC < 8 would shift every later byte: the message is dropped."""
    from bus.n2k.fastpacket import Reassembler

    r = Reassembler(timeout=0.75)
    # frame 0 of a 7-byte message cut to its two header bytes, then a full frame 1
    assert r.push(0, 126996, bytes([0xC0, 7]), 0.0) is None
    assert r.push(0, 126996, bytes([0xC1, 0, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]), 0.01) is None
    assert r.counters["bad_length"] == 1 and r.counters["delivered"] == 0
    # a 20-byte message (3 frames) whose middle frame is short
    payload = bytes(range(20))
    assert r.push(1, 126996, bytes([0x20, 20]) + payload[:6], 0.0) is None
    assert r.push(1, 126996, bytes([0x21]) + payload[6:10], 0.01) is None
    assert r.push(1, 126996, bytes([0x22]) + payload[13:20], 0.02) is None
    assert r.counters["delivered"] == 0 and r.in_progress == 0
    # the same message whole is delivered
    assert r.push(1, 126996, bytes([0x40, 20]) + payload[:6], 0.0) is None
    assert r.push(1, 126996, bytes([0x41]) + payload[6:13], 0.01) is None
    assert r.push(1, 126996, bytes([0x42]) + payload[13:20], 0.02) == payload
