"""The compiled frame path (`bus.native`, mypyc) against the pure-Python source: the same results.

In one process: the modules as imported (compiled when `python -m bus.native build` has run) beside a copy
run from their `.py` source (`native.load_pure`). In another: ``STAND_PURE_PYTHON=1`` imports the source
although a build is there. Without a build both sides are the interpreter's, and the tests still pass."""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

from bus import native
from bus.n2k import fastpacket, ids, pgns, systime

ROOT = Path(__file__).resolve().parents[2]
PURE_PGNS = native.load_pure("bus.n2k.pgns")
PURE_FP = native.load_pure("bus.n2k.fastpacket")
PURE_IDS = native.load_pure("bus.n2k.ids")
PURE_TIME = native.load_pure("bus.n2k.systime")


def _values(d: pgns.PgnDef, rng: random.Random) -> dict[str, object]:
    out: dict[str, object] = {}
    for f in d.fields:
        if f.kind in (pgns.RESERVED, pgns.SPARE):
            continue
        if f.kind == pgns.STRING_FIX:
            out[f.name] = "".join(rng.choice("ABC xyz019") for _ in range(rng.randint(0, f.length // 8)))
            continue
        lo = -(1 << (f.length - 1)) if f.signed else 0
        hi = (1 << (f.length - 1)) - 1 if f.signed else (1 << f.length) - 1
        out[f.name] = rng.choice((lo, hi, 0, rng.randint(lo, hi), rng.randint(lo, hi)))
    return out


def _outcome(fn, *args):  # type: ignore[no-untyped-def]
    try:
        return ("ok", fn(*args))
    except Exception as exc:  # the same exception class and message on both paths
        return (type(exc).__name__, str(exc))


@pytest.mark.parametrize("pgn", sorted(pgns.PGNS))
def test_every_pgn_encodes_and_decodes_alike(pgn: int) -> None:
    rng = random.Random(pgn)
    d, p = pgns.PGNS[pgn], PURE_PGNS.PGNS[pgn]
    for _ in range(40):
        values = _values(d, rng)
        payload = d.encode(values)
        assert payload == p.encode(values)
        assert d.decode(payload) == p.decode(payload)
        # (129285 has a variable length: encode_raw refuses it on both paths, encode_route_wp codes it)
        assert _outcome(pgns.encode_raw, pgn, values) == _outcome(PURE_PGNS.encode_raw, pgn, values)
        junk = bytes(rng.randrange(256) for _ in range(d.length))
        assert d.decode(junk) == p.decode(junk) and d.reserved_ok(junk) == p.reserved_ok(junk)
    # bad input: the same error on both paths (a float, a bool, a str, out of range, an unknown field,
    # a short payload)
    name = next(f.name for f in d.fields if f.kind not in (pgns.RESERVED, pgns.SPARE, pgns.STRING_FIX))
    for bad in ({name: 1.5}, {name: True}, {name: "x"}, {name: 1 << 70}, {"noSuchField": 1}):
        assert _outcome(d.encode, bad) == _outcome(p.encode, bad)
    assert _outcome(d.decode, b"\x00") == _outcome(p.decode, b"\x00")


def test_route_wp_codes_alike() -> None:
    wps = [pgns.RouteWaypoint(i, f"WP{i}", 10_000_000 * i - 5, -7 * i) for i in range(5)]
    pure = [PURE_PGNS.RouteWaypoint(w.wp_id, w.name, w.latitude, w.longitude) for w in wps]
    payload = pgns.encode_route_wp({"routeId": 2}, "R", wps)
    assert payload == PURE_PGNS.encode_route_wp({"routeId": 2}, "R", pure)
    a, b = pgns.decode_route_wp(payload), PURE_PGNS.decode_route_wp(payload)
    assert (a.header, a.route_name, [(w.wp_id, w.name, w.latitude, w.longitude) for w in a.waypoints]) == (
        b.header, b.route_name, [(w.wp_id, w.name, w.latitude, w.longitude) for w in b.waypoints])
    assert _outcome(pgns.decode_route_wp, payload[:20]) == _outcome(PURE_PGNS.decode_route_wp, payload[:20])


def test_fast_packets_split_and_reassemble_alike() -> None:
    rng = random.Random(7)
    fast = sorted(pgn for pgn, d in pgns.PGNS.items() if d.fast)
    a, b = fastpacket.FastPacketSender(), PURE_FP.FastPacketSender()
    ra, rb = fastpacket.Reassembler(), PURE_FP.Reassembler()
    for k in range(300):
        pgn = rng.choice(fast)
        payload = bytes(rng.randrange(256) for _ in range(rng.randint(1, 223)))
        fa, fb = a.frames(pgn, payload), b.frames(pgn, payload)
        assert fa == fb
        if k % 7 == 0 and len(fa) > 2:  # a lost frame: both discard alike
            del fa[1]
        if k % 11 == 0:
            fa = fa + fa[:1]  # a repeated first frame
        got_a = [ra.push(35, pgn, f, k * 0.1) for f in fa]
        got_b = [rb.push(35, pgn, f, k * 0.1) for f in fa]
        assert got_a == got_b
    assert ra.counters == rb.counters


def test_identifiers_and_system_time_alike() -> None:
    rng = random.Random(3)
    for _ in range(2000):
        prio, src = rng.randrange(8), rng.randrange(254)
        pgn = rng.choice((59904, 60928, 126208, 126992, 127245, 127250, 129029, 65300, 61184))
        dst = rng.randrange(256)
        assert _outcome(ids.compose, prio, pgn, src, dst) == _outcome(PURE_IDS.compose, prio, pgn, src, dst)
        aid = rng.randrange(1 << 29)
        assert ids.split(aid) == PURE_IDS.split(aid) and ids.split_plain(aid) == PURE_IDS.split_plain(aid)
        t = rng.uniform(0.0, 4e9)
        assert systime.to_raw(t) == PURE_TIME.to_raw(t)


def _status(env: dict[str, str]) -> dict[str, object]:
    out = subprocess.run([sys.executable, "-m", "bus.native_cli", "status", "--json"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(out.stdout)  # type: ignore[no-any-return]


def test_pure_python_is_selected_by_the_environment() -> None:
    env = {k: v for k, v in os.environ.items() if k != native.PURE_ENV}
    pure = _status({**env, native.PURE_ENV: "1"})
    assert pure["pure_requested"] is True and not any(pure["compiled"].values())  # type: ignore[union-attr]
    default = _status(env)
    built = default["built"] and not default["stale"]
    assert all(default["compiled"].values()) == built  # type: ignore[union-attr]


def test_a_changed_source_makes_the_build_stale(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    stamp = tmp_path / "_native.json"
    monkeypatch.setattr(native, "STAMP", stamp)
    assert native.stale()  # no build
    stamp.write_text(json.dumps(native.digests()))
    assert not native.stale()
    stamp.write_text(json.dumps({**native.digests(), "bus.n2k.pgns": "0" * 64}))
    assert native.stale()


def test_sentence_text_formats_alike() -> None:
    """`bus.nmea0183_text` (the checksum and the builders' field formatting) compiled and pure: the same text
    for the values a sensor measures, NaN, infinities, -0, ties and out-of-range spikes included."""
    from bus import nmea0183_text as text

    pure = native.load_pure("bus.nmea0183_text")
    rng = random.Random(17)
    specials = [0.0, -0.0, math.nan, math.inf, -math.inf, 0.005, -0.005, 0.125, 359.995, 360.0, -1e-12,
                6.283185307179586, 2.5e-5, 1e300, -7.25]
    values = specials + [rng.uniform(-10, 10) for _ in range(300)]
    values += [rng.uniform(-1e4, 1e5) for _ in range(100)]
    for x in values:
        for nd in (0, 1, 2, 4):
            assert text.measured(x, nd) == pure.measured(x, nd)
            assert text.num(x, nd) == pure.num(x, nd)
            assert text.deg360(x, nd) == pure.deg360(x, nd)
            assert text.measured_heading(x, nd) == pure.measured_heading(x, nd)
        if math.isfinite(x):
            for carry in (True, False):
                assert text.latlon(x, 2, "N", "S", carry) == pure.latlon(x, 2, "N", "S", carry)
            assert text.hhmmss(abs(x) * 1e4) == pure.hhmmss(abs(x) * 1e4)
            assert text.hhmmss(x) == pure.hhmmss(x)
    assert text.measured(None, 2) is None and text.num(None, 1) is None and text.deg360(None) is None
    for _ in range(300):
        body = "".join(rng.choice("ABCDEFGHNT0123456789.,-nai") for _ in range(rng.randint(0, 80)))
        assert text.checksum(body) == pure.checksum(body)
        assert text.line("HEHDT", body.split(",")) == pure.line("HEHDT", body.split(","))
    # the bus side's builders give the same sentences on either path (their text is `nmea0183_text`'s)
    assert text.checksum("GPGLL,4916.45,N,12311.12,W,225444,A") == 0x31
    assert text.checksum("é") == pure.checksum("é")
