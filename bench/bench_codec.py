"""Encode and decode rates of the NMEA 2000 raw codec, side by side with baselines, in one run.

Messages: 127250 Vessel Heading (single frame) and 127237 Heading/Track control (21 bytes, fast packet:
4 frames). "encode" = raw field integers -> CAN frame payloads (fast-packet split included); "decode" =
frame payloads -> raw field integers (fast-packet reassembly included).

Also NMEA 0183 HDT: our builder and strict gate (checksum, length, ranges, SI) beside plain pynmea2.

Our codec twice: as imported (compiled by mypyc when `python -m bus.native build` has run: issue 17) and
`pure`, the same source run by the interpreter (`bus.native.load_pure`), side by side.

Baselines, same fields, same machine, same run:
  * naive     a per-field bit-string codec (format each field as a binary string, join, int(), to_bytes)
  * cantools  cantools 45 Message.encode/decode with the same layout built in code (plus our fast-packet
              split and reassembly for 127237; cantools knows no fast packet)
  * nmea2000  PyPI nmea2000 (Rust core) decoding python-can Messages to SI values (decode only)

Rates are per CPU second of this process (time.process_time), best of 5 interleaved rounds.

    .venv/bin/python bench/bench_codec.py [--seconds 0.2] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bus import native  # noqa: E402
from bus.n2k import fastpacket, ids, pgns  # noqa: E402
from bus.n2k.fastpacket import FastPacketSender, Reassembler  # noqa: E402

VALUES = {
    127250: {"sid": 1, "heading": 21537, "deviation": 32767, "variation": -436, "reference": 0},
    127237: {
        "rudderLimitExceeded": 0,
        "offHeadingLimitExceeded": 0,
        "offTrackLimitExceeded": 0,
        "override": 0,
        "steeringMode": 4,
        "turnMode": 0,
        "headingReference": 0,
        "commandedRudderDirection": 1,
        "commandedRudderAngle": 1745,
        "headingToSteerCourse": 22689,
        "track": 65535,
        "rudderLimit": 6109,
        "offHeadingLimit": 3491,
        "radiusOfTurnOrder": 32767,
        "rateOfTurnOrder": 559,
        "offTrackLimit": 32767,
        "vesselHeading": 21537,
    },
}


def calibrate(fn: Callable[[], Any], seconds: float) -> int:
    """Calls that take about `seconds`."""
    n = 1
    while True:
        t0 = time.process_time()
        for _ in range(n):
            fn()
        dt = time.process_time() - t0
        if dt > 0.02:
            return max(1, int(n * seconds / dt))
        n *= 2


def rates(fns: dict[str, Callable[[], Any]], seconds: float, rounds: int = 5) -> dict[str, float]:
    """Calls per CPU second of each function (process time, so that other processes on a shared machine
    do not count), best of `rounds` rounds; each round measures every function in turn."""
    counts = {k: calibrate(f, seconds) for k, f in fns.items()}
    best = dict.fromkeys(fns, 0.0)
    for _ in range(rounds):
        for k, f in fns.items():
            n = counts[k]
            t0 = time.process_time()
            for _ in range(n):
                f()
            best[k] = max(best[k], n / (time.process_time() - t0))
    return best


# --- ours ---------------------------------------------------------------------------------------------


def ours(pgn: int, pg: Any = pgns, fp: Any = fastpacket) -> tuple[Callable[[], Any], Callable[[], Any]]:
    """Our codec: `bus.n2k.pgns` and `bus.n2k.fastpacket` as imported (compiled when `bus.native` built them),
    or the modules given (`native.load_pure`: the same source run by the interpreter)."""
    d = pg.get(pgn)
    values = VALUES[pgn]
    if not d.fast:
        payload = d.encode(values)
        return (lambda: d.encode(values)), (lambda: d.decode(payload))
    sender = fp.FastPacketSender()
    frames = sender.frames(pgn, d.encode(values))
    reasm = fp.Reassembler()

    def enc() -> list[bytes]:
        return sender.frames(pgn, d.encode(values))

    def dec() -> dict[str, int] | None:
        out = None
        for f in frames:
            p = reasm.push(35, pgn, f, 0.0)
            if p is not None:
                out = d.decode(p)
        return out

    return enc, dec


# --- baseline 1: naive bit strings ------------------------------------------------------------------------


def naive(pgn: int) -> tuple[Callable[[], Any], Callable[[], Any]]:
    d = pgns.get(pgn)
    values = VALUES[pgn]
    nbits = 8 * d.length

    def encode(vals: dict[str, int]) -> bytes:
        bits = ["1"] * nbits  # LSB first
        for f in d.fields:
            if f.kind == pgns.SPARE:
                v = 0
            elif f.kind == pgns.RESERVED:
                v = (1 << f.length) - 1
            else:
                v = vals.get(f.name, pgns.na_value(f))
                if f.signed and v < 0:
                    v += 1 << f.length
            s = format(v, f"0{f.length}b")[::-1]
            bits[f.offset : f.offset + f.length] = list(s)
        return int("".join(reversed(bits)), 2).to_bytes(d.length, "little")

    def decode(payload: bytes) -> dict[str, int]:
        s = format(int.from_bytes(payload, "little"), f"0{nbits}b")[::-1]
        out: dict[str, int] = {}
        for f in d.fields:
            if f.kind in (pgns.RESERVED, pgns.SPARE):
                continue
            v = int(s[f.offset : f.offset + f.length][::-1], 2)
            if f.signed and v >= 1 << (f.length - 1):
                v -= 1 << f.length
            out[f.name] = v
        return out

    payload = encode(values)
    assert payload == d.encode(values), "naive baseline disagrees"
    if not d.fast:
        return (lambda: encode(values)), (lambda: decode(payload))
    sender = FastPacketSender()
    frames = sender.frames(pgn, payload)
    reasm = Reassembler()

    def dec() -> dict[str, int] | None:
        out = None
        for f in frames:
            p = reasm.push(35, pgn, f, 0.0)
            if p is not None:
                out = decode(p)
        return out

    return (lambda: sender.frames(pgn, encode(values))), dec


# --- baseline 2: cantools ------------------------------------------------------------------------------


def cantools_codec(pgn: int) -> tuple[Callable[[], Any], Callable[[], Any]] | None:
    try:
        from cantools.database.can import Message, Signal
    except ImportError:
        return None
    d = pgns.get(pgn)
    signals = [
        Signal(f.name, start=f.offset, length=f.length, byte_order="little_endian", is_signed=f.signed)
        for f in d.fields
        if f.kind not in (pgns.RESERVED, pgns.SPARE)
    ]
    msg = Message(
        frame_id=ids.compose(2, pgn, 35),
        name=d.id,
        length=d.length,
        signals=signals,
        is_extended_frame=True,
        unused_bit_pattern=0xFF,
    )
    values = VALUES[pgn]
    payload = msg.encode(values, scaling=False, padding=True)
    assert payload == d.encode(values), "cantools baseline disagrees"
    if not d.fast:
        return (lambda: msg.encode(values, scaling=False, padding=True)), (
            lambda: msg.decode(payload, decode_choices=False, scaling=False)
        )
    sender = FastPacketSender()
    frames = sender.frames(pgn, payload)
    reasm = Reassembler()

    def dec() -> Any:
        out = None
        for f in frames:
            p = reasm.push(35, pgn, f, 0.0)
            if p is not None:
                out = msg.decode(p, decode_choices=False, scaling=False)
        return out

    return (lambda: sender.frames(pgn, msg.encode(values, scaling=False, padding=True))), dec


# --- reference: PyPI nmea2000 decode ---------------------------------------------------------------------


def nmea2000_decode(pgn: int) -> Callable[[], Any] | None:
    try:
        import can
        from nmea2000 import NMEA2000Decoder
    except ImportError:
        return None
    d = pgns.get(pgn)
    payload = d.encode(VALUES[pgn])
    frames = FastPacketSender().frames(pgn, payload) if d.fast else [payload]
    msgs = [can.Message(arbitration_id=ids.compose(2, pgn, 35), is_extended_id=True, data=f) for f in frames]
    dec = NMEA2000Decoder(units="si")

    def run() -> Any:
        out = None
        for m in msgs:
            r = dec.decode(m)
            if r is not None:
                out = r
        return out

    assert run() is not None
    return run


def nmea0183_rates(seconds: float) -> dict[str, float]:
    """HDT: our strict gate (parse + checks + SI) and builder, beside plain pynmea2 (parse, render)."""
    import pynmea2

    from bus import nmea0183

    gate = nmea0183.SentenceGate()
    line = nmea0183.hdt(2.1537)
    fns: dict[str, Callable[[], Any]] = {
        "ours_encode": lambda: nmea0183.hdt(2.1537),
        "ours_decode": lambda: nmea0183.to_si(gate.feed(line)),
        "pynmea2_encode": lambda: str(pynmea2.HDT("HE", "HDT", ("123.40", "T"))),
        "pynmea2_decode": lambda: pynmea2.parse(line, check=True).heading,
    }
    return rates(fns, seconds)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.2, help="time per measurement (default 0.2)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    results: dict[str, dict[str, float | None]] = {}
    for pgn in (127250, 127237):
        fns: dict[str, Callable[[], Any]] = {}
        fns["ours_encode"], fns["ours_decode"] = ours(pgn)
        fns["pure_encode"], fns["pure_decode"] = ours(
            pgn, native.load_pure("bus.n2k.pgns"), native.load_pure("bus.n2k.fastpacket"))
        fns["naive_encode"], fns["naive_decode"] = naive(pgn)
        ct = cantools_codec(pgn)
        if ct:
            fns["cantools_encode"], fns["cantools_decode"] = ct
        nd = nmea2000_decode(pgn)
        if nd:
            fns["nmea2000_decode"] = nd
        results[str(pgn)] = dict(rates(fns, args.seconds))
    results["HDT"] = dict(nmea0183_rates(args.seconds))
    if args.json:
        print(
            json.dumps(
                {"unit": "messages per CPU second", "python": sys.version.split()[0],
                 "compiled": native.is_compiled(pgns), "results": results}
            )
        )
        return 0
    how = "compiled (bus.native, mypyc)" if native.is_compiled(pgns) else "pure Python (not built)"
    print(f"NMEA 2000 codec, messages per CPU second (Python {sys.version.split()[0]}, best of 5 rounds); "
          f"ours: {how}, pure: the same source on the interpreter")
    print(f"{'PGN':<22} {'codec':<10} {'encode':>12} {'decode':>12}")
    names = {"127250": "127250 (1 frame)", "127237": "127237 (4 frames)", "HDT": "NMEA 0183 HDT"}
    for pgn, row in results.items():
        for codec in ("ours", "pure", "naive", "cantools", "nmea2000", "pynmea2"):
            if f"{codec}_encode" not in row and f"{codec}_decode" not in row:
                continue
            enc, dec = row.get(f"{codec}_encode"), row.get(f"{codec}_decode")
            fe = f"{enc:12,.0f}" if enc else f"{'-':>12}"
            fd = f"{dec:12,.0f}" if dec else f"{'-':>12}"
            print(f"{names[pgn]:<22} {codec:<10} {fe} {fd}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
