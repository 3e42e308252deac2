"""`stand sniff`: decode NMEA 2000 frames and NMEA 0183 sentences, live or from a log file.

One line per message, engineering units (degrees for people), the sender's node name (from the address
claims seen): ::

    stand sniff --can socketcan:vcan0            # or -i socketcan -c vcan0
    stand sniff --file candump.log               # candump -L / -l, python-can .log / .asc, NMEA 0183 lines
    stand sniff --file run/candump.log.gz        # a .gz log (the run folder's default) gunzipped on the fly
    stand sniff --file run/candump.log --jsonl   # {"pgn", "src", "dst", "prio", "fields": {canboat id: SI}}
    stand sniff --nmea udp:127.0.0.1:10110

`N2kDecoder` is the reusable part: feed it `can.Message`s, get `Decoded` records (fast packets reassembled,
NAMEs tracked). `decode_nmea_line` does the same for a NMEA 0183 line.
"""

from __future__ import annotations

import argparse
import datetime as dt
import gzip
import json
import math
import sys
import time
import zlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import can

from bus import nmea0183
from bus.busload import NMEA2000_BITRATE, message_bits
from bus.cli_common import UsageError, number, print_json
from bus.logfiles import PYTHON_CAN_SUFFIXES, LogFormatError, format_suffix, log_path, open_log, parse_candump
from bus.n2k import ids, pgns, units
from bus.n2k.claim import NameTable
from bus.n2k.fastpacket import Reassembler
from bus.record import add_bus_arguments, open_bus_from_args

__all__ = ["Decoded", "N2kDecoder", "format_text", "to_json", "decode_nmea_line", "add_parser", "run"]


@dataclass
class Decoded:
    timestamp: float
    pgn: int
    src: int
    dst: int
    prio: int
    description: str
    node: str
    fields: dict[str, Any]  #: canboat id -> SI value (None: not available)
    payload: bytes = b""
    status: dict[str, str] = field(default_factory=dict)  #: field -> "ok" | "n/a" | "error" | "reserved"


def layout_of(pgn: int, payload: bytes) -> pgns.PgnDef | None:
    """The layout of a frame: a standard PGN's, or the project's proprietary 65300/65301 when the payload
    carries the project's header (`pgns.PROPRIETARY`, `proprietary_header_ok`); None if unknown."""
    d = pgns.PGNS.get(pgn)
    if d is None and pgn in pgns.PROPRIETARY and pgns.proprietary_header_ok(payload):
        d = pgns.PROPRIETARY[pgn]
    return d


class N2kDecoder:
    """Stateful decoder of a stream of CAN frames (one per bus): fast packets, NAMEs, SI values."""

    def __init__(self, fast_packet_timeout: float = 0.75) -> None:
        self.names = NameTable()
        self.reassembler = Reassembler(fast_packet_timeout)
        self.counters: Counter[str] = Counter()
        self.bits = 0  #: bits on a real CAN bus, stuffing included (`bus.busload.message_bits`)
        self.t_first: float | None = None
        self.t_last = 0.0

    def decode(self, msg: can.Message) -> Decoded | None:
        """The message completed by this frame, or None (non-NMEA 2000 frame, fast packet in progress)."""
        if not msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
            self.counters["non_n2k_frames"] += 1
            return None
        self.counters["frames"] += 1
        if not msg.is_fd:
            self.bits += message_bits(msg)
        if self.t_first is None:
            self.t_first = float(msg.timestamp or 0.0)
        self.t_last = float(msg.timestamp or 0.0)
        prio, pgn, src, dst = ids.split(msg.arbitration_id)
        data = bytes(msg.data)
        ts = float(msg.timestamp or 0.0)
        if pgn in pgns.FAST_PACKET_PGNS:
            payload = self.reassembler.push(src, pgn, data, ts)
            if payload is None:
                return None
        else:
            payload = data
        if pgn == 60928 and len(payload) >= 8:
            self.names.on_claim(src, int.from_bytes(payload[:8], "little"))
        d = layout_of(pgn, payload)
        fields: dict[str, Any] = {}
        status: dict[str, str] = {}
        desc = "Unknown PGN"
        if d is not None:
            desc = d.description
            try:
                raw = d.decode(payload)
                texts = d.decode_text(payload)
            except pgns.DecodeError:
                self.counters["decode_errors"] += 1
                desc = d.description + " (short payload)"
            else:
                fields = dict(units.def_to_si(d, raw))
                fields.update(texts)
                status = units.def_status(d, raw)
                if d.variable and pgn == pgns.ROUTE_WP_PGN:  # the route's name and waypoints too
                    try:
                        info = pgns.decode_route_wp(payload)
                    except pgns.DecodeError:
                        self.counters["decode_errors"] += 1
                        desc = d.description + " (short payload)"
                    else:
                        fields["routeName"] = info.route_name
                        fields["list"] = [
                            {"wpId": w.wp_id, "wpName": w.name, "wpLatitude": w.latitude * 1e-7,
                             "wpLongitude": w.longitude * 1e-7} for w in info.waypoints]
        elif (fallback := pgns.proprietary_range(pgn)) is not None:
            desc = fallback  # another manufacturer's (or ours under another header): as canboat names it
            fields = dict(pgns.proprietary_fields(payload))
        elif pgn == 126464 and payload:
            desc = "PGN List (Transmit and Receive)"
            fields = {
                "functionCode": payload[0],
                "pgns": [int.from_bytes(payload[i : i + 3], "little") for i in range(1, len(payload) - 2, 3)],
            }
        self.counters["messages"] += 1
        return Decoded(ts, pgn, src, dst, prio, desc, self.names.node_name(src), fields, payload, status)

    def bus_load(self) -> dict[str, float]:
        """Bits, seconds (first to last frame) and load in % of 250 kbit/s, stuffing included."""
        span = self.t_last - self.t_first if self.t_first is not None else 0.0
        bps = self.bits / span if span > 0 else 0.0
        return {
            "bits": self.bits,
            "seconds": span,
            "bits_per_second": bps,
            "percent_of_250k": 100.0 * bps / NMEA2000_BITRATE,
        }


# --- output -------------------------------------------------------------------------------------------


def _text_value(d: pgns.PgnDef | None, name: str, value: Any, status: str) -> str:
    if value is None:
        return status if status in ("error", "reserved") else "n/a"
    if d is None or isinstance(value, list):
        return str(value)
    try:
        f = d.field(name)
    except KeyError:
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if f.kind == pgns.LOOKUP:
        label = pgns.LOOKUPS.get(f.lookup, {}).get(int(value))
        return f"{label} ({value})" if label else str(value)
    if f.kind == pgns.BITLOOKUP:
        names = pgns.BITLOOKUPS.get(f.lookup, {})
        on = [names.get(b, f"bit{b}") for b in range(f.length) if int(value) >> b & 1]
        return f"{'|'.join(on) or 'none'} (0x{int(value):02X})"
    if d.pgn == 126992 and name == "date":
        return (dt.date(1970, 1, 1) + dt.timedelta(days=int(value))).isoformat()
    if d.pgn == 126992 and name == "time":
        s = float(value)
        return f"{int(s // 3600):02d}:{int(s % 3600 // 60):02d}:{s % 60:07.4f}"
    if f.unit == "rad":
        return f"{math.degrees(value):.2f}°"
    if f.unit == "rad/s":
        return f"{math.degrees(value):.3f}°/s"
    if f.unit == "m/s":
        return f"{value:.2f} m/s"
    if f.unit == "deg":
        return f"{value:.7f}°"
    if f.unit == "s":
        return f"{value:g} s"
    if f.unit:
        return f"{value:g} {f.unit}"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _clock(ts: float) -> str:
    if ts > 1e8:
        return dt.datetime.fromtimestamp(ts, dt.UTC).strftime("%H:%M:%S.%f")[:-3]
    return f"{ts:12.3f}"


def format_text(m: Decoded, all_fields: bool = False) -> str:
    """One line for people. Fields that are not available (their n/a sentinel) are left out, as canboat's
    analyzer does, unless `all_fields`; error and reserved sentinels are always shown. The description is
    never cut (a proprietary PGN must read as one)."""
    d = layout_of(m.pgn, m.payload)
    dst = "all" if m.dst == ids.GLOBAL else str(m.dst)
    head = (
        f"{_clock(m.timestamp)} {m.pgn:6d} {m.description:<28s} {m.src:3d} {m.node:<18.18s}"
        f" -> {dst:>3s} p{m.prio}"
    )
    if not m.fields:
        return f"{head}  {m.payload.hex().upper()}"
    parts = [
        f"{k}={_text_value(d, k, v, m.status.get(k, 'ok'))}"
        for k, v in m.fields.items()
        if all_fields or not (v is None and m.status.get(k, "ok") in ("n/a", "ok"))
    ]
    return f"{head}  " + " ".join(parts)


def to_json(m: Decoded) -> dict[str, Any]:
    obj: dict[str, Any] = {
        "pgn": m.pgn,
        "src": m.src,
        "dst": m.dst,
        "prio": m.prio,
        "fields": m.fields,
        "timestamp": m.timestamp,
        "description": m.description,
        "node": m.node,
    }
    if not m.fields:
        obj["payload"] = m.payload.hex().upper()
    return obj


def decode_nmea_line(line: str, gate: nmea0183.SentenceGate) -> dict[str, Any] | None:
    """SI values of one NMEA 0183 line (a leading timestamp or tag before "$"/"!" is ignored)."""
    i = min((k for k in (line.find("$"), line.find("!")) if k >= 0), default=-1)
    if i < 0:
        return None
    s = gate.feed(line[i:].strip())
    if s is None:
        return None
    return nmea0183.to_si(s)


def _nmea_text(v: dict[str, Any]) -> str:
    parts = []
    for k, x in v.items():
        if k in ("type", "talker"):
            continue
        if x is None:
            parts.append(f"{k}=n/a")
        elif isinstance(x, float) and k in (
            "heading",
            "heading_to_steer",
            "track",
            "cog",
            "rudder",
            "rudder_port",
            "rudder_limit",
            "off_heading_limit",
            "vessel_heading",
        ):
            parts.append(f"{k}={math.degrees(x):.2f}°")
        elif isinstance(x, float) and k in ("rot", "rate"):
            parts.append(f"{k}={math.degrees(x):.3f}°/s")
        elif isinstance(x, float) and k in ("stw", "sog"):
            parts.append(f"{k}={x:.2f} m/s")
        elif isinstance(x, float):
            parts.append(f"{k}={x:.7g}")
        else:
            parts.append(f"{k}={x}")
    return f"NMEA0183 {v['talker']}{v['type']}  " + " ".join(parts)


# --- the command line ----------------------------------------------------------------------------------


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sniff",
        help="decode NMEA 2000 / NMEA 0183 traffic live or from a log",
        description="Decode NMEA 2000 frames (CAN) and NMEA 0183 sentences, live or from a log file, one "
        "line per message in engineering units with the sender's node name.",
    )
    add_bus_arguments(p)
    p.add_argument(
        "--nmea", metavar="SPEC", help="NMEA 0183 port: udp:HOST:PORT | tcp:HOST:PORT | serial:DEV | ..."
    )
    p.add_argument(
        "--file", "-f", metavar="LOG", help="decode a log file (candump -L/-l, .log, .asc, NMEA 0183)"
    )
    p.add_argument("--jsonl", action="store_true", help="one JSON object per message (SI units, canboat ids)")
    p.add_argument(
        "--all-fields",
        action="store_true",
        help="text lines: show the fields that are not available too (as n/a); they are left out by default",
    )
    p.add_argument(
        "--json", action="store_true", help="print only a JSON summary (counts per PGN) at the end"
    )
    p.add_argument(
        "--pgn", type=number(0, 0x1FFFF, integer=True), action="append", metavar="PGN",
        help="show only these PGNs, 0..131071 (repeatable)"
    )
    p.add_argument("--count", type=number(1, 10**12, integer=True), metavar="N", help="stop after N messages")
    p.add_argument("--duration", type=number(0, 1e9, lo_open=True, unit="s"), metavar="S",
                   help="stop after S seconds (live)")
    p.add_argument(
        "--query-names",
        action="store_true",
        help="live: send one ISO request for address claims (from the null address 254) at start, so that "
        "nodes that claimed before the sniffer started are named too (the sniffer is passive otherwise)",
    )
    p.set_defaults(func=run)


class _Out:
    def __init__(self, args: argparse.Namespace, stream: TextIO) -> None:
        self.jsonl = bool(args.jsonl)
        self.all_fields = bool(getattr(args, "all_fields", False))
        self.summary = bool(args.json)
        self.only = set(args.pgn) if args.pgn else None
        self.count = args.count
        self.stream = stream
        self.shown = 0
        self.by_pgn: Counter[str] = Counter()

    @property
    def done(self) -> bool:
        return self.count is not None and self.shown >= self.count

    def n2k(self, m: Decoded) -> None:
        if self.only is not None and m.pgn not in self.only:
            return
        self.shown += 1
        self.by_pgn[str(m.pgn)] += 1
        if self.summary:
            return
        if self.jsonl:
            line = json.dumps(to_json(m), allow_nan=False, default=str)
        else:
            line = format_text(m, self.all_fields)
        self.stream.write(line + "\n")

    def nmea(self, v: dict[str, Any]) -> None:
        if self.only is not None:
            return
        self.shown += 1
        self.by_pgn[str(v["type"])] += 1
        if self.summary:
            return
        if self.jsonl:
            obj = {
                "nmea": v["type"],
                "talker": v["talker"],
                "fields": {k: x for k, x in v.items() if k not in ("type", "talker")},
            }
            self.stream.write(json.dumps(obj, default=str) + "\n")
        else:
            self.stream.write(_nmea_text(v) + "\n")


def _file_lines(path: Path) -> Iterator[str]:
    try:
        with open_log(path) as fh:  # FILE.gz gunzipped on the fly
            yield from fh
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:  # a truncated or corrupt .gz
        raise UsageError(f"{path}: not a valid gzip file ({exc})") from None


def _sniff_file(path: Path, out: _Out, dec: N2kDecoder, gate: nmea0183.SentenceGate) -> dict[str, int]:
    bad = 0
    if format_suffix(path) in PYTHON_CAN_SUFFIXES:
        try:
            reader = can.LogReader(str(path))  # python-can gunzips FILE.asc.gz itself
        except (ValueError, OSError) as exc:
            raise UsageError(f"cannot read {path}: {exc}") from None
        try:
            for msg in reader:
                m = dec.decode(msg)
                if m is not None:
                    out.n2k(m)
                if out.done:
                    break
        except (ValueError, IndexError) as exc:
            raise UsageError(f"{path}: not a valid {path.suffix} log ({exc})") from None
        return {"bad_lines": 0}
    frames = 0
    for line in _file_lines(path):
        if "$" in line or "!" in line:
            v = decode_nmea_line(line, gate)
            if v is not None:
                out.nmea(v)
        else:
            try:
                frame = parse_candump(line)
            except LogFormatError:
                bad += 1
                continue
            if frame is None:
                continue
            frames += 1
            m = dec.decode(frame)
            if m is not None:
                out.n2k(m)
        if out.done:
            break
    return {"bad_lines": bad}


def _open_nmea(spec: str) -> Any:
    """The NMEA 0183 port to sniff (`bus.transports.nmea_ports`): a UDP spec listens (as OpenCPN does on
    10110), a TCP spec connects to the talker's server."""
    from bus.transports.nmea_ports import open_port

    try:
        return open_port(spec, bind=spec.startswith("udp"))
    except (ValueError, OSError) as exc:
        raise UsageError(f"cannot open NMEA 0183 port {spec!r}: {exc}") from None


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except BrokenPipeError:  # `stand sniff ... | head`
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


def _run(args: argparse.Namespace) -> int:
    out = _Out(args, sys.stdout)
    dec = N2kDecoder()
    gate = nmea0183.SentenceGate(sentences=None, talkers=None, log_interval=60.0)
    if args.count is not None and args.count < 1:
        raise UsageError("--count must be >= 1")
    extra: dict[str, int] = {}
    if args.file:
        path = log_path(args.file)  # run/candump.log finds run/candump.log.gz
        if not path.is_file():
            raise UsageError(f"no such file: {path}")
        if args.can or args.interface or args.channel or args.nmea:
            raise UsageError("--file cannot be combined with a live bus or port")
        extra = _sniff_file(path, out, dec, gate)
        if not dec.counters["frames"] and not gate.counters.get("accepted"):
            bad = extra.get("bad_lines", 0)
            raise UsageError(f"{path}: nothing to decode: no CAN frames, no NMEA 0183 sentences"
                             + (f" ({bad} unreadable lines)" if bad else " (an empty file)"))
    else:
        bus = open_bus_from_args(args)
        port = _open_nmea(args.nmea) if args.nmea else None
        if bus is None and port is None:
            raise UsageError(
                "name something to sniff: --can SPEC, -i INTERFACE -c CHANNEL, --nmea SPEC or --file LOG"
            )
        if bus is not None and getattr(args, "query_names", False):
            request = can.Message(
                arbitration_id=ids.compose(6, 59904, ids.NULL, ids.GLOBAL),
                is_extended_id=True,
                data=pgns.encode_raw(59904, {"pgn": 60928}),
            )
            try:
                bus.send(request)
            except can.CanError as exc:
                print(f"sniff: could not send the name query: {exc}", file=sys.stderr)
        t0 = time.monotonic()
        try:
            while not out.done:
                if args.duration is not None and time.monotonic() - t0 >= args.duration:
                    break
                if bus is not None:
                    msg: can.Message | None = bus.recv(0.05 if port is not None else 0.2)
                    while msg is not None:
                        m = dec.decode(msg)
                        if m is not None:
                            out.n2k(m)
                        if out.done:
                            break
                        msg = bus.recv(0.0)
                if port is not None:
                    for line in port.recv_lines(0.05 if bus is None else 0.0):
                        v = decode_nmea_line(line, gate)
                        if v is not None:
                            out.nmea(v)
                sys.stdout.flush()
        except KeyboardInterrupt:
            pass
        finally:
            if bus is not None:
                bus.shutdown()
            if port is not None:
                port.close()
    sys.stdout.flush()
    fp = dict(dec.reassembler.counters)
    nmea_dropped = {k: v for k, v in gate.counters.items() if k != "accepted" and v}
    if args.json:
        print_json(
            {
                "messages": out.shown,
                "by_type": dict(out.by_pgn),
                "frames": dec.counters["frames"],
                "fast_packet": fp,
                "nmea0183_dropped": nmea_dropped,
                "nodes": {str(a): str(n) for a, n in dec.names.items()},
                "bus_load": dec.bus_load(),
                **extra,
            }
        )
    else:
        problems = {k: v for k, v in fp.items() if k != "delivered" and v}
        if extra.get("bad_lines") or problems or nmea_dropped:
            print(
                f"sniff: {extra.get('bad_lines', 0)} unreadable lines, fast packet {problems or 'ok'}, "
                f"NMEA 0183 dropped {nmea_dropped or 0}",
                file=sys.stderr,
            )
    return 0
