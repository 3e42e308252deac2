"""Hostile NMEA 2000 input (property tests): the raw decoder, the SI layer, the firmware HAL and the
fast-packet reassembler.

Whatever arrives, `decode_raw` raises only `DecodeError` and returns integers within each field's width,
the HAL never raises and lets nothing out of range reach the core, and the reassembler never raises and
delivers only payloads that were sent whole.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus.n2k import pgns
from bus.n2k.fastpacket import MAX_PAYLOAD, FastPacketSender, Reassembler
from hil_tests.hostile import HAL_PGNS, FastPacketTarget, N2kTarget

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
TABLE = sorted(pgns.PGNS)
DATA_KINDS = (pgns.NUMBER, pgns.LOOKUP, pgns.PGN_FIELD)
#: the fixed-length PGNs: a variable-length one (129285) is coded whole by its own functions
#: (`encode_route_wp`, round-tripped in tests/bus/test_track_pgns.py); `encode_raw` refuses it
FIXED = [p for p in TABLE if not pgns.get(p).variable]


@SETTINGS
@given(st.sampled_from(TABLE), st.binary(max_size=240))
def test_decode_raw_only_decode_error_and_fields_within_their_width(pgn, payload):
    d = pgns.get(pgn)
    try:
        raw = pgns.decode_raw(pgn, payload)
    except pgns.DecodeError:
        assert len(payload) < d.length
        return
    assert len(payload) >= d.length
    for f in d.fields:
        if f.kind not in DATA_KINDS:
            continue
        v = raw[f.name]
        assert type(v) is int
        lo, hi = (-(1 << (f.length - 1)), (1 << (f.length - 1)) - 1) if f.signed else (0, f.mask)
        assert lo <= v <= hi, (f.name, v)


def _field_values(d: pgns.PgnDef):
    strategies = {}
    for f in d.fields:
        if f.kind in DATA_KINDS:
            strategies[f.name] = st.integers(pgns.min_valid(f), pgns.na_value(f))
    return st.fixed_dictionaries(strategies)


@SETTINGS
@given(st.sampled_from(FIXED).flatmap(lambda p: st.tuples(st.just(p), _field_values(pgns.get(p)))))
def test_encode_decode_round_trip(case):
    pgn, values = case
    payload = pgns.encode_raw(pgn, values)
    assert len(payload) == pgns.get(pgn).length
    assert pgns.decode_raw(pgn, payload) == values


def _extreme(f: pgns.Field):
    lo, na = pgns.min_valid(f), pgns.na_value(f)
    picks = {lo, na, na - 1, na - 2, pgns.max_valid(f), pgns.max_valid(f) + 1, 0, 1}
    return st.sampled_from(sorted(v for v in picks if lo <= v <= na))


@SETTINGS
@given(st.sampled_from(HAL_PGNS), st.integers(0, 255), st.binary(max_size=40))
def test_hal_random_payloads_never_crash_never_out_of_range(pgn, src, payload):
    assert N2kTarget()(pgn, src, payload) == []


@SETTINGS
@given(st.sampled_from([p for p in HAL_PGNS if p in pgns.PGNS]).flatmap(
    lambda p: st.tuples(st.just(p), st.fixed_dictionaries(
        {f.name: _extreme(f) for f in pgns.get(p).fields if f.kind in DATA_KINDS}))),
    st.integers(0, 255))
def test_hal_sentinels_and_limits_never_reach_the_core(case, src):
    pgn, values = case
    target = N2kTarget()
    assert target(pgn, src, pgns.encode_raw(pgn, values)) == []
    # the same message twice: the repeated SID is stale, still nothing out of range
    assert target(pgn, src, pgns.encode_raw(pgn, values)) == []


messages = st.lists(st.tuples(st.integers(0, 3), st.sampled_from([126996, 127237, 129029]),
                              st.binary(max_size=MAX_PAYLOAD)), min_size=1, max_size=8)


def _frames(msgs):
    senders: dict[int, FastPacketSender] = {}
    out = []
    for src, pgn, payload in msgs:
        fs = senders.setdefault(src, FastPacketSender()).frames(pgn, payload)
        out.append([(src, pgn, f, 0.01) for f in fs])
    return out


@SETTINGS
@given(messages)
def test_fast_packet_clean_stream_delivers_everything_in_order(msgs):
    r = Reassembler()
    got = []
    now = 0.0
    for frames in _frames(msgs):
        for src, pgn, data, dt in frames:
            now += dt
            out = r.push(src, pgn, data, now)
            if out is not None:
                got.append((src, pgn, out))
    assert got == list(msgs)
    assert r.counters["delivered"] == len(msgs) and r.in_progress == 0


hostile_op = st.tuples(st.sampled_from(["drop", "dup", "swap", "garbage", "gap", "short"]),
                       st.integers(0, 10_000), st.binary(min_size=0, max_size=8))


@SETTINGS
@given(messages, st.lists(hostile_op, max_size=12), st.booleans())
def test_fast_packet_hostile_stream_never_delivers_a_mixed_payload(msgs, ops, interleave):
    per_msg = _frames(msgs)
    stream = []
    if interleave:  # round-robin across messages (frames of one source/PGN stay in order)
        while any(per_msg):
            for fs in per_msg:
                if fs:
                    stream.append(fs.pop(0))
    else:
        stream = [f for fs in per_msg for f in fs]
    for op, pos, blob in ops:
        if not stream:
            break
        i = pos % len(stream)
        src, pgn, data, dt = stream[i]
        if op == "drop":
            del stream[i]
        elif op == "dup":
            stream.insert(i, stream[i])
        elif op == "swap" and i + 1 < len(stream):
            stream[i], stream[i + 1] = stream[i + 1], stream[i]
        elif op == "garbage":
            stream.insert(i, (src, pgn, blob, dt))
        elif op == "gap":
            stream[i] = (src, pgn, data, 2.0)
        elif op == "short":
            stream[i] = (src, pgn, data[: len(blob)], dt)
    sent: dict[tuple[int, int], set[bytes]] = {}
    for src, pgn, payload in msgs:
        sent.setdefault((src, pgn), set()).add(payload)
    assert FastPacketTarget()(stream, sent) == []
