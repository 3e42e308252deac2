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
import subprocess
import sys
import time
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


def encode_input(mode: int, frames: list[tuple[int, bytes]], slot: bytes = b"") -> bytes:
    """The target's input: mode, [slot A], frames (a batch ends after each System Time)."""
    b = bytearray([mode | (4 if slot else 0)])
    b += slot[:64].ljust(64, b"\xff") if slot else b""
    for aid, data in frames:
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
