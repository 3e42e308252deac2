"""Property tests: bad input never crashes a node, and the reassembler never delivers a wrong message."""

from __future__ import annotations

import can
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus.n2k import pgns
from bus.n2k.claim import make_name
from bus.n2k.fastpacket import Reassembler, split_frames
from bus.n2k.node import N2kNode
from bus.nmea0183 import SentenceGate

FAST = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@FAST
@given(st.one_of(st.binary(max_size=120), st.text(max_size=120)))
def test_gate_never_raises(line):
    gate = SentenceGate()
    assert gate.feed(line) is None or gate.counters["accepted"] == 1
    assert gate.counters["accepted"] + gate.dropped == 1


@FAST
@given(st.text(alphabet="$!*,.-0123456789ABCDEFHTGPRMCVWSAN", max_size=60))
def test_gate_never_raises_on_near_sentences(body):
    gate = SentenceGate(sentences=None, talkers=None)
    gate.feed(body)
    from bus.nmea0183 import checksum

    gate.feed(f"${body}*{checksum(body):02X}")
    assert gate.counters["accepted"] + gate.dropped == 2


@FAST
@given(st.sampled_from(sorted(pgns.PGNS)), st.binary(max_size=140))
def test_decode_raises_only_decode_error(pgn, payload):
    try:
        raw = pgns.decode_raw(pgn, payload)
    except pgns.DecodeError:
        assert len(payload) < pgns.get(pgn).length
    else:
        assert set(raw) <= {f.name for f in pgns.get(pgn).fields}


@FAST
@given(st.lists(st.tuples(st.integers(0, 0x1FFFFFFF), st.binary(max_size=8), st.booleans()), max_size=40))
def test_node_survives_random_frames(clock, frames):
    bus = can.Bus(interface="virtual", channel="fuzz-node", ignore_config=True)
    try:
        node = N2kNode(bus, make_name("autopilot", 1), 10, clock=clock)
        node.start()
        out: list = []
        for arb, data, ext in frames:
            node.on_frame(
                can.Message(arbitration_id=arb if ext else arb & 0x7FF, is_extended_id=ext, data=data), out
            )
            clock.advance(0.01)
        for m in out:
            assert m.raw is None or m.pgn in pgns.PGNS
    finally:
        bus.shutdown()


@FAST
@given(
    payloads=st.lists(st.binary(min_size=7, max_size=60), min_size=1, max_size=4),
    ops=st.lists(
        st.tuples(st.sampled_from(["keep", "drop", "dup", "swap"]), st.integers(0, 30)), max_size=12
    ),
)
def test_reassembler_delivers_only_sent_messages(payloads, ops):
    frames: list[bytes] = []
    for seq, p in enumerate(payloads):
        frames += split_frames(p, seq & 7)
    for op, i in ops:
        if not frames:
            break
        i %= len(frames)
        if op == "drop":
            del frames[i]
        elif op == "dup":
            frames.insert(i, frames[i])
        elif op == "swap" and i + 1 < len(frames):
            frames[i], frames[i + 1] = frames[i + 1], frames[i]
    r = Reassembler()
    got = [p for p in (r.push(7, 127237, f, 0.0) for f in frames) if p is not None]
    for p in got:
        assert p in payloads
    if not ops:
        assert got == payloads


@FAST
@given(
    st.one_of(
        st.binary(max_size=100),
        st.text(max_size=100),
        st.text(alphabet="$!*,.-0123456789ABCDEFHTGPRMCVWSANQ", max_size=80),
    )
)
def test_parse_line_raises_only_nmea_error(line):
    from bus.nmea0183 import NmeaError, checksum, parse_line, to_si

    for candidate in (line, f"${line}*{checksum(line) if isinstance(line, str) else 0:02X}"):
        try:
            s = parse_line(candidate, talkers=None)
        except NmeaError:
            continue
        to_si(s)  # never raises on an accepted sentence
