"""Bus load on a 250 kbit/s NMEA 2000 bus, from a CAN log: exact frame lengths, bit stuffing included.

    .venv/bin/python bench/bench_busload.py LOG [--bitrate 250000] [--duration S] [--top 10] [--json]
    .venv/bin/python bench/bench_busload.py --synthetic 60 [--json]

LOG is a candump log (``-L`` / ``-l``: ``(ts) iface ID#DATA``, or candump's default text format) or a
python-can log (``.asc``, ``.blf``, ...), read by `bus.logfiles.read_can_log`. The load is the sum of the
exact stuffed frame lengths (`bus.busload`, interframe space included) over the time the log spans (first
to last timestamp, or ``--duration``). Side by side, the same frames counted without stuffing and with the
usual worst-case stuffing formula.

``--synthetic S`` builds S seconds of an assumed default-wiring traffic table instead of reading a log
(see SYNTHETIC below; an estimate until a real stand log is measured).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from collections.abc import Iterable
from pathlib import Path

import can

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bus.busload import NMEA2000_BITRATE, BusLoad, bus_load  # noqa: E402
from bus.n2k.ids import pgn_of  # noqa: E402

# (PGN, priority, source, frames per message, messages per second): the default wiring in real time as
# assumed before the nodes exist (heading and speed go as NMEA 0183, so they are not on CAN).
SYNTHETIC = [
    (127245, 2, 0x80, 1, 10.0),   # rudder order, autopilot (direction/angle order), 10 Hz task
    (127245, 2, 0x81, 1, 10.0),   # rudder position from the steering gear / rudder sensor, 10 Hz
    (127237, 2, 0x80, 4, 1.0),    # heading/track control status, 21 bytes = 4 fast-packet frames
    (126993, 7, 0x80, 1, 1 / 60), # heartbeats of the autopilot and the plant's nodes
    (126993, 7, 0x81, 1, 1 / 60),
    (126993, 7, 0x82, 1, 1 / 60),
    (126993, 7, 0x83, 1, 1 / 60),
    (126993, 7, 0x84, 1, 1 / 60),
    (126992, 3, 0x84, 1, 1.0),    # system time from the GNSS node
]


def synthetic(seconds: float, seed: int = 1) -> list[can.Message]:
    rng = random.Random(seed)
    out: list[can.Message] = []
    for pgn, prio, src, frames, rate in SYNTHETIC:
        can_id = (prio << 26) | (pgn << 8) | src
        n = int(seconds * rate + 1e-9)
        for k in range(n):
            t = k / rate
            for f in range(frames):
                out.append(can.Message(timestamp=t + 0.0005 * f, arbitration_id=can_id,
                                       data=bytes(rng.randrange(256) for _ in range(8))))
    out.sort(key=lambda m: m.timestamp)
    return out


def report(load: BusLoad, top: int) -> list[str]:
    d = load.as_dict()
    lines = [
        f"frames {load.frames} over {load.seconds:.3f} s ({d['frames_per_second']:.1f} frames/s), "
        f"skipped {load.skipped}",
        f"bus {load.bitrate} bit/s",
        f"{'counting':<28}{'bits':>10}{'bit/s':>12}{'load %':>9}",
    ]
    for name, bits in (("exact (stuffing included)", load.bits), ("no stuffing", load.unstuffed_bits),
                       ("worst-case stuffing", load.worst_case_bits)):
        bps = bits / load.seconds if load.seconds > 0 else float("nan")
        lines.append(f"{name:<28}{bits:>10}{bps:>12.0f}{100 * bps / load.bitrate:>9.3f}")
    lines.append(f"stuff bits: {load.stuff_bits} ({load.stuff_bits / max(1, load.frames):.2f} per frame)")
    by_pgn: dict[int, list[int]] = {}
    for can_id, (frames, bits) in load.per_id.items():
        row = by_pgn.setdefault(pgn_of(can_id), [0, 0])
        row[0] += frames
        row[1] += bits
    lines.append(f"{'PGN':>8}{'frames':>9}{'bit/s':>10}{'share %':>9}")
    for pgn, (frames, bits) in sorted(by_pgn.items(), key=lambda kv: -kv[1][1])[:top]:
        bps = bits / load.seconds if load.seconds > 0 else float("nan")
        lines.append(f"{pgn:>8}{frames:>9}{bps:>10.0f}{100 * bits / max(1, load.bits):>9.1f}")
    return lines


def main(argv: Iterable[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("log", nargs="?", help="candump or python-can log file")
    ap.add_argument("--bitrate", type=int, default=NMEA2000_BITRATE)
    ap.add_argument("--duration", type=float, default=None,
                    help="seconds the log spans (default: from its timestamps)")
    ap.add_argument("--synthetic", type=float, metavar="SECONDS",
                    help="use the assumed traffic table instead of a log")
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(None if argv is None else list(argv))
    if (args.log is None) == (args.synthetic is None):
        print("bench_busload: error: give a LOG file or --synthetic SECONDS", file=sys.stderr)
        return 2
    bad_lines = 0
    try:
        if args.synthetic is not None:
            msgs = synthetic(args.synthetic)
            source = f"synthetic {args.synthetic:g} s"
            duration = args.duration if args.duration is not None else args.synthetic
        else:
            from bus.logfiles import LogStats, read_can_log

            stats = LogStats()
            msgs = list(read_can_log(args.log, stats))
            bad_lines = stats.bad_lines
            source = args.log
            duration = args.duration
        load = bus_load(msgs, bitrate=args.bitrate, duration=duration)
    except (OSError, ValueError) as exc:
        print(f"bench_busload: error: {exc}", file=sys.stderr)
        return 2
    if load.frames == 0 or load.seconds <= 0:
        print(f"bench_busload: error: {source}: not enough frames to measure a rate", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"source": source, "bad_lines": bad_lines, **load.as_dict()}))
    else:
        print(f"source: {source}" + (f" ({bad_lines} bad lines skipped)" if bad_lines else ""))
        print("\n".join(report(load, args.top)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
