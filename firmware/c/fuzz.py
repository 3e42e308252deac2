"""libFuzzer on the C node's receive path (firmware/c/app/fuzz/fuzz_rx.c): builds the target, seeds its
corpus and runs it.

Seeds: the golden NMEA 2000 vectors (`../shared/vectors/n2k_golden.candump.log`, when there) and a stand
log (`app/fuzz/seed.candump.log.gz`: the boot, the panel's commands and some ticks of a recorded run, all
NMEA 2000 wiring), each as a whole and in windows of ticks, in lockstep and real time, with and without
accept-any, and with a valid settings slot in the store. The target aborts when a value out of the HAL's
range reaches the core, and on any sanitizer finding (address, undefined behaviour).

    python -m firmware.c.fuzz [--seconds 60] [--corpus DIR] [--json]

Last line: `fuzz: N runs in S s, C inputs in the corpus, 0 crashes`. Exit 0 only without a crash;
2 (one line) when clang or its fuzzer runtime is missing."""

from __future__ import annotations

import argparse
import gzip
import json
import re
import shutil
import struct
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from firmware.settings import DEFAULTS, encode_slot

C_DIR = Path(__file__).resolve().parent
ROOT = C_DIR.parent.parent
TARGET = C_DIR / "build" / "fuzz" / "fuzz_rx"
SEED_LOG = C_DIR / "app" / "fuzz" / "seed.candump.log.gz"
DICT = C_DIR / "app" / "fuzz" / "n2k.dict"
GOLDEN = ROOT.parent / "shared" / "vectors" / "n2k_golden.candump.log"
_LINE = re.compile(r"^\(\d+\.\d+\)\s+\S+\s+([0-9A-Fa-f]{8})#([0-9A-Fa-f]*)\s*$")
PGN_TIME = 126992
MODES = (1, 3, 0, 2)  # lockstep, lockstep + accept any, real time, real time + accept any


class FuzzError(Exception):
    pass


def frames_of(text: str, skip_src: int = 20) -> list[tuple[int, bytes]]:
    """The frames of a candump -L log (extended identifiers), without the autopilot's own."""
    out = []
    for line in text.splitlines():
        m = _LINE.match(line.strip())
        if not m:
            continue
        aid = int(m.group(1), 16)
        if aid & 0xFF == skip_src:
            continue
        out.append((aid, bytes.fromhex(m.group(2))[:8]))
    return out


LINE_ID = 0xFFFFFFFF  #: a record of NMEA 0183 text (no CAN identifier has the top 3 bits set)


def encode_input(mode: int, frames: Sequence[tuple[int, bytes] | str], slot: bytes = b"") -> bytes:
    """The target's input: mode, [slot A], frames (a batch ends after each System Time); a str is an NMEA
    0183 line (CR LF added) in records of 8 bytes (mode bit 4: heading and speed from NMEA 0183)."""
    b = bytearray([mode | (4 if slot else 0)])
    b += slot[:64].ljust(64, b"\xff") if slot else b""
    for item in frames:
        if isinstance(item, str):
            text = (item + "\r\n").encode("latin-1", "replace")
            for k in range(0, len(text), 8):
                chunk = text[k : k + 8]
                b += LINE_ID.to_bytes(4, "little") + bytes([len(chunk)]) + chunk.ljust(8, b"\xff")
            continue
        aid, data = item
        end = ((aid >> 8) & 0x3FFFF) == PGN_TIME and ((aid >> 16) & 0xFF) >= 240
        b += aid.to_bytes(4, "little") + bytes([len(data) | (0x80 if end else 0)]) + data.ljust(8, b"\xff")
    return bytes(b)


def seeds() -> list[bytes]:
    out: list[bytes] = []
    logs = []
    if GOLDEN.exists():
        logs.append(frames_of(GOLDEN.read_text()))
    with gzip.open(SEED_LOG, "rt") as fh:
        logs.append(frames_of(fh.read()))
    slot = encode_slot(DEFAULTS.with_changes(rudder_limit=2000), 9)
    for frames in logs:
        for mode in MODES:
            out.append(encode_input(mode, frames[:600]))
        for start in range(0, len(frames), 150):
            out.append(encode_input(MODES[(start // 150) % 4], frames[start : start + 150]))
        out.append(encode_input(1, frames[:300], slot))
    for aid, data in logs[0][:40]:
        out.append(encode_input(1, [(aid, data)]))
    out += route_seeds()
    out += n0183_seeds()
    return out


def _nmea(body: str) -> str:
    cs = 0
    for ch in body.encode("latin-1"):
        cs ^= ch
    return f"${body}*{cs:02X}"


def n0183_seeds() -> list[bytes]:
    """Heading and speed on NMEA 0183 (HDT, THS, ROT, VHW, the tick marker) with System Time and the rudder
    on NMEA 2000, in lockstep and real time: values valid, NaN, out of range, bad checksums and framing."""
    out = []
    for variant in range(3):
        items: list[tuple[int, bytes] | str] = []
        for t in range(1, 40):
            hdg = (t * 7.3) % 360.0
            v = f"{hdg:.2f}"
            if variant == 1 and t % 3 == 0:
                v = ["nan", "400.00", "1e2", "", "-0.00", "359.999"][(t // 3) % 6]
            items += [_nmea(f"HEHDT,{v},T"), _nmea(f"HEROT,{(t % 9 - 4) * 11.5:.2f},A"),
                      _nmea(f"VWVHW,{hdg:.1f},T,,M,{t * 0.4:.2f},N,{t * 0.4 * 1.852:.2f},K"),
                      _nmea(f"PSSTK,{t}")]
            if variant == 2:
                items += [_nmea("HETHS,12.5,A"), _nmea("HEHDT,12.0,T")[:-2] + "00", "$HEHDT,12.0,T",
                          _nmea("XXHDT,1.0,T"), _nmea("GPRMC,,V,,,,,,,,,,N"), _nmea("VWVHW,,T,,M,,N,,K")]
            items.append((_id(2, 127245, 13), struct.pack("<BBhhH", 0, 0xF8, 0x7FFF, 120, 0xFFFF)))
            items.append((_id(3, PGN_TIME, 12), struct.pack("<BBHI", t, 0xF0, 20000, 1000 * t)))
        out.append(encode_input(1 | 16, items))
        out.append(encode_input(0 | 16, items))
    return out


def _split(payload: bytes, seq: int) -> list[bytes]:
    """A fast packet's frames (bus.n2k.fastpacket.split_frames; firmware/c imports nothing of bus/)."""
    frames = [bytes((seq << 5, len(payload))) + payload[:6]]
    for k, pos in enumerate(range(6, len(payload), 7)):
        frames.append(bytes(((seq << 5) | (k + 1),)) + payload[pos : pos + 7])
    return [f.ljust(8, b"\xff") for f in frames]


def _id(prio: int, pgn: int, src: int) -> int:
    return (prio << 26) | (pgn << 8) | src  # PDU2 (all of these), global


def route_payload(start: int, wps: list[tuple[int, int, int]], bad: int = 0) -> bytes:
    """A 129285 payload (fixed part, the name "R", reserved, waypoints id / name / lat / lon in 1e-7 deg);
    bad 1: the last latitude not available, 2: the last longitude out of range, 3: cut short (undecodable),
    4: the name's control byte 2 (undecodable)."""
    p = bytearray(struct.pack("<HHHHB", start, len(wps), 0, 1, 0xE0))
    p += bytes((3, 2 if bad == 4 else 1)) + b"R\xff"
    for wid, lat, lon in wps:
        p += struct.pack("<H", wid) + bytes((7, 1)) + b"WP%03d" % wid + struct.pack("<ii", lat, lon)
    if bad == 1:
        p[-8:-4] = struct.pack("<i", 0x7FFFFFFF)
    elif bad == 2:
        p[-4:] = struct.pack("<i", 1_800_000_001)
    return bytes(p[:-3] if bad == 3 else p)


def route_seeds() -> list[bytes]:
    """The chart plotter's route and track (129285 Route/WP Information, 129284, 129283) with System Time:
    a route of 12 waypoints in two messages, the navigation data along it, and hostile routes (a position
    not available, out of range, more waypoints than the table holds, a payload cut short, a bad string)."""
    out = []
    for bad, n in ((0, 12), (1, 6), (2, 6), (3, 6), (4, 6), (0, 40)):
        step = 9_000 if n < 40 else 300_000
        wps = [(i, 436_000_000 + step * i, 50_000_000 + (step // 2) * i) for i in range(n)]
        frames: list[tuple[int, bytes]] = []
        seq = 0
        for k in range(0, n, 10):
            frames += [(_id(6, 129285, 30), f) for f in _split(route_payload(k, wps[k : k + 10], bad), seq)]
            seq = (seq + 1) & 7
        for t in range(1, 30):
            flags = 0x10 if t > 20 else 0  # True, great circle; the arrival circle entered late on
            nav = struct.pack("<BIBIHHHIIiih", t, 300_000 - 10_000 * t, flags, 0xFFFFFFFF, 0xFFFF, 7854, 7800,
                              t // 10, t // 10 + 1, 0x7FFFFFFF, 0x7FFFFFFF, 0x7FFF)
            frames.append((_id(3, 129283, 30), struct.pack("<BBiH", t, 0x30, 100 * t, 0xFFFF)))
            frames += [(_id(3, 129284, 30), f) for f in _split(nav, seq)]
            seq = (seq + 1) & 7
            frames.append((_id(3, PGN_TIME, 12), struct.pack("<BBHI", t, 0xF0, 20000, 1000 * t)))
        out.append(encode_input(1, frames))
        out.append(encode_input(3, frames))
    return out


def build() -> Path:
    if shutil.which("clang") is None:
        raise FuzzError("clang not found (apt-get install clang: Debian's clang has libFuzzer)")
    r = subprocess.run(["make", "-s", "-C", str(C_DIR), "fuzz"], capture_output=True, text=True)
    if r.returncode != 0:
        raise FuzzError(f"make fuzz failed: {(r.stderr or r.stdout).strip().splitlines()[-1:]}")
    return TARGET


def run(seconds: int, corpus: Path, max_len: int = 8192) -> dict[str, object]:
    target = build()
    corpus.mkdir(parents=True, exist_ok=True)
    for i, s in enumerate(seeds()):
        (corpus / f"seed-{i:03d}").write_bytes(s)
    artifacts = corpus.parent / (corpus.name + "-crashes")
    artifacts.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    r = subprocess.run([str(target), f"-max_total_time={seconds}", f"-max_len={max_len}", "-timeout=10",
                        f"-dict={DICT}",
                        "-rss_limit_mb=1024", "-print_final_stats=1", f"-artifact_prefix={artifacts}/",
                        str(corpus)], capture_output=True, text=True)
    wall = time.monotonic() - t0
    log = r.stderr
    runs = 0
    for m in re.finditer(r"stat::number_of_executed_units:\s*(\d+)", log):
        runs = int(m.group(1))
    crashes = sorted(p.name for p in artifacts.iterdir())
    return {"runs": runs, "seconds": round(wall, 1), "corpus": sum(1 for _ in corpus.iterdir()),
            "crashes": len(crashes), "crash_files": crashes, "exit": r.returncode,
            "tail": log.strip().splitlines()[-12:] if r.returncode else []}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m firmware.c.fuzz", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=int, default=60, help="libFuzzer -max_total_time (default 60)")
    ap.add_argument("--corpus", type=Path, default=C_DIR / "build" / "fuzz" / "corpus",
                    help="corpus folder (kept between runs; default firmware/c/build/fuzz/corpus)")
    ap.add_argument("--json", action="store_true", help="one JSON object")
    args = ap.parse_args(argv)
    if not 1 <= args.seconds <= 7 * 86400:
        print(f"{ap.prog}: error: --seconds must be 1..604800, not {args.seconds}", file=sys.stderr)
        return 2
    try:
        res = run(args.seconds, args.corpus)
    except (FuzzError, OSError) as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res))
    else:
        tail = res["tail"]
        for line in tail if isinstance(tail, list) else []:
            print(line)
        print(f"fuzz: {res['runs']} runs in {res['seconds']} s, {res['corpus']} inputs in the corpus, "
              f"{res['crashes']} crashes")
    return 0 if res["crashes"] == 0 and res["exit"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
