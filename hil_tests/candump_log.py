"""candump `-L` lines and their independent decoding with PyPI `nmea2000` (not the project's codec).

The system tests judge the bus traffic with a decoder the project did not write: the canboat database as
packaged by PyPI `nmea2000`. This module only parses the log text and drives that decoder (the line
format and the identifier's PGN come from their owners, `bus.logfiles` and `bus.n2k.ids`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bus.logfiles import candump_line, read_log_text
from bus.n2k.ids import pgn_of

_LINE_RE = re.compile(
    r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#([0-9A-Fa-f]*)(?:\s+[RT])?\s*$"
)


@dataclass(frozen=True)
class Frame:
    t: float
    channel: str
    can_id: int
    extended: bool
    data: bytes

    @property
    def key(self) -> tuple[int, bool, bytes]:
        """What makes two frames equal on the wire (timestamps and channel aside)."""
        return (self.can_id, self.extended, self.data)

    @property
    def pgn(self) -> int:
        return pgn_of(self.can_id)

    @property
    def source(self) -> int:
        return self.can_id & 0xFF

    def line(self) -> str:
        return candump_line(self.t, self.channel, self.can_id, self.data, extended=self.extended)


def parse_line(line: str) -> Frame | None:
    m = _LINE_RE.match(line.strip())
    if not m:
        return None
    ident = m.group(3)
    return Frame(float(m.group(1)), m.group(2), int(ident, 16), len(ident) == 8, bytes.fromhex(m.group(4)))


def read_frames(path: Path | str) -> list[Frame]:
    """The frames of a candump log; `path` may name candump.log when the run folder has candump.log.gz."""
    frames = []
    for line in read_log_text(Path(path)).splitlines():
        fr = parse_line(line)
        if fr is not None:
            frames.append(fr)
    return frames


def decode_frames(frames: list[Frame]) -> list[Any]:
    """Decode extended frames with PyPI nmea2000 (SI units); returns its NMEA2000Message objects."""
    from nmea2000 import NMEA2000Decoder

    dec = NMEA2000Decoder(units="si")
    out = []
    for fr in frames:
        if not fr.extended:
            continue
        msg = dec.decode(fr.line())
        if msg is not None:
            out.append(msg)
    return out


def decode_timed(frames: list[Frame]) -> list[tuple[float, Any]]:
    """(time of the message's last frame, NMEA2000Message) for the extended frames, PyPI nmea2000 (SI)."""
    from nmea2000 import NMEA2000Decoder

    dec = NMEA2000Decoder(units="si")
    out = []
    for fr in frames:
        if fr.extended:
            msg = dec.decode(fr.line())
            if msg is not None:
                out.append((fr.t, msg))
    return out


def fields_of(msg: Any) -> dict[str, Any]:
    """{field id: value} of a decoded message (lookups as their raw code)."""
    out = {}
    for f in msg.fields:
        out[f.id] = f.raw_value if isinstance(f.value, str) and isinstance(f.raw_value, int) else f.value
    return out


def _same(expected: Any, got: Any, tol: float = 1e-9) -> bool:
    if expected is None or got is None:
        return expected is None and got is None
    if isinstance(expected, float) or isinstance(got, float):
        try:
            return math.isclose(float(expected), float(got), rel_tol=tol, abs_tol=tol)
        except (TypeError, ValueError):
            return False
    return bool(expected == got)


def field_disagreements(golden_msg: dict[str, Any], msg: Any) -> list[str]:
    """Fields of a golden-vector record (n2k_golden.json) on which the decoded message differs."""
    problems = []
    if msg.PGN != golden_msg["pgn"]:
        return [f"PGN {msg.PGN} != {golden_msg['pgn']}"]
    for attr, key in (("source", "source"), ("destination", "destination"), ("priority", "priority")):
        if getattr(msg, attr) != golden_msg[key]:
            problems.append(f"{attr} {getattr(msg, attr)} != {golden_msg[key]}")
    decoded = {f.id: f for f in msg.fields}
    for fid, exp in golden_msg["fields"].items():
        f = decoded.get(fid)
        if f is None:
            problems.append(f"{fid} missing")
            continue
        if "label" in exp:  # a lookup: nmea2000 gives the label as value and the code as raw_value
            ok = _same(exp["value"], f.raw_value) and _same(exp["label"], f.value)
        else:
            ok = _same(exp["value"], f.value)
        if not ok:
            problems.append(f"{fid}: {f.value!r} (raw {f.raw_value!r}) != {exp.get('value')!r}")
    return problems
