"""The text of NMEA 0183 sentences: the checksum and the field formatting of the builders in `bus.nmea0183`.

Apart from `bus/nmea0183.py` (which registers pynmea2 sentence classes: mypyc cannot compile a class built
on pynmea2's) so that the compiled frame path (`bus/native.py`, mypyc) builds it: the plant sends about
three sentences a tick (HDT, ROT, the tick marker; the GNSS burst once a second), each one formatted and
checksummed here. `bus.nmea0183` re-exports `checksum`; its builders call the rest. The same source runs
compiled or not (`tests/bus/test_native.py` checks both give the same text).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["checksum", "line", "hdt_measured", "rot_measured"]


def checksum(body: str) -> int:
    """XOR of the characters between "$"/"!" and "*" (the argument excludes both)."""
    c = 0
    for b in body.encode("ascii", errors="replace"):
        c ^= b
    return c


def line(address: str, fields: Sequence[str]) -> str:
    """``$<address>,<fields>*hh``, unchecked (the builders' `measured` path and `tick_marker`)."""
    body = address + "," + ",".join(fields)
    return f"${body}*{checksum(body):02X}"


def deg360(rad: float | None, nd: int = 2) -> str | None:
    if rad is None or not math.isfinite(rad):
        return None
    d = math.degrees(rad) % 360.0
    s = f"{d:.{nd}f}"
    return f"{0.0:.{nd}f}" if float(s) >= 360.0 else s


def num(x: float | None, nd: int) -> str | None:
    if x is None or not math.isfinite(x):
        return None
    s = f"{x:.{nd}f}"
    return s[1:] if s.startswith("-") and float(s) == 0.0 else s


def measured(x: float | None, nd: int) -> str | None:
    """A value as a sensor measured it: no range check, no rounding of -0; NaN and infinities as their
    text (``nan``, ``inf``: the stand's sensor faults, which the receiver must drop); None: no field."""
    return None if x is None else f"{x:.{nd}f}"


def measured_heading(rad: float, nd: int) -> str:
    """A measured heading in degrees: as `measured`, except that a heading that rounds to 360 or to -0
    prints as 0 (``0.00``); a spike outside 0..360 and NaN stay as measured."""
    s = f"{math.degrees(rad):.{nd}f}"
    if s[0] in "-3" and s.startswith(("-0.", "360.")) and float(s) in (0.0, 360.0):
        return f"{0.0:.{nd}f}"
    return s


def hdt_measured(heading: float, talker: str = "HE") -> str:
    """``$HEHDT,x.xx,T`` as the gyro measured it (`bus.nmea0183.hdt(..., measured=True)`; here for the plant
    node's gyro, which sends it and `rot_measured`'s ROT every tick: one compiled call each)."""
    return line(talker + "HDT", (measured_heading(heading, 2), "T"))


def rot_measured(rate: float | None, talker: str = "HE") -> str:
    """``$HEROT,x.xx,A``, the rate (rad/s) in degrees per minute as measured (`bus.nmea0183.rot`)."""
    dpm = None if rate is None else math.degrees(rate) * 60.0
    return line(talker + "ROT", (measured(dpm, 2) or "", "A"))


def latlon(value: float, width: int, pos: str, neg: str, carry: bool = True) -> tuple[str, str]:
    """ddmm.mmmm and its hemisphere; `carry` False (`measured`) leaves minutes that round to 60 as 60.0000."""
    a = abs(value)
    deg = int(a)
    minutes = (a - deg) * 60.0
    if carry and round(minutes, 4) >= 60.0:
        deg += 1
        minutes = 0.0
    return f"{deg:0{width}d}{minutes:07.4f}", pos if value >= 0 else neg


def hhmmss(t: float) -> str:
    t = t % 86400.0
    h = int(t // 3600)
    m = int((t % 3600) // 60)
    s = t - 3600 * h - 60 * m
    return f"{h:02d}{m:02d}{s:05.2f}"
