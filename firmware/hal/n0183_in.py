"""NMEA 0183 input driver: sentences -> validated wire-unit samples and commands in the `InputLatch`.

The driver has its own lean sentence splitter (framing, checksum, length, talker, field count) instead of
building a pynmea2 object per sentence: it is on the per-tick path, and it is what a microcontroller port
would do. Its rules are those of `bus.nmea0183` (IEC 61162-1): `$`, a 2-letter talker (one of
`bus.nmea0183.KNOWN_TALKERS`) and a 3-letter formatter, comma-separated fields, `*hh` checksum (XOR of
the characters between `$` and `*`) required and checked, at most 82 characters including CR LF,
printable ASCII only. Anything else is dropped and counted
(`n0183.<reason>`), logged at a limited rate, and never reaches the core.

| sentence | use | validation |
|---|---|---|
| HDT, THS | heading (`--heading-from n0183`) | 0..360°, `T` / status A |
| ROT | rate of turn (°/min) | status A, within ±1 rad/s |
| VHW | speed through water (kn, else km/h) | 0..30 m/s |
| RSA | rudder feedback, only with `rudder=True` | status A, within ±45° |
| HTC | commands, only from accepted ports | S/H engage, M standby; limits; turn orders (below); heading |
| ACN | acknowledge (command `A`), only from accepted ports | |
| XTE | NAV: cross-track error (NM, steer L = the ship right of the track) | status A A, units N |
| APB | NAV: cross-track error, track bearing, arrival / perpendicular | status A A; bearings T (else: RMB) |
| RMB | NAV: cross-track error, bearing (true) and range to the waypoint, arrival | status A |
| PSSTK | the lockstep tick marker (`$PSSTK,<tick>*hh`), see docs/nodes.md | |

HTC's turn orders (issue 12): turn mode R (radius) / T (rate; N or empty: no change), commanded radius of
turn (NM, 50 m..30 km), commanded rate of turn (°/min, magnitude, nonzero, at most 1 rad/s); the commanded
rudder direction L / R with a heading to steer: the autopilot turns that way to it (the long way if need
be; empty: the short way; another letter: the heading is dropped). Applied in the order limits, turn orders,
mode, heading; a field out of range or not a number is dropped and counted, the others still apply.

Track control (NAV mode, issue 19): the navigation data go to the core when the track's bearing, the bearing
and the range to the destination are all known: APB (True bearings) and RMB together, or RMB alone (Signal
K's APB gives magnetic bearings: the track is then `bearing + asin(xte / range)` from RMB, exact on a straight
leg). RTE / WPL (the route, for the next leg's bearing) are not read yet: without them the core turns at the
plotter's sequencing (no wheel-over point).

Sentences the autopilot does not use (RMC, VTG, ...) are counted in `InputLatch.skipped` and skipped.

The sensor sentences' numbers (HDT, THS, ROT, VHW) are read in integers (`firmware.hal.n0183_num`: a plain
decimal, `[+-]digits[.digits]`; an exponent or spaces are not a number, as an empty field; `nan` / `inf`
texts are `nan`), the functions the C node runs (`firmware/c/app/ap_n0183.c`), so that both give the same
wire values; the checksum is two hex digits and the tick marker 1-9 decimal digits, in both.
"""

from __future__ import annotations

import math
import re
from collections import deque
from typing import Any

from bus.nmea0183 import KNOWN_TALKERS, TICK_MARKER
from firmware.hal import wire
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.n0183_num import decimal_e4, heading_from_e4, rot_from_e4, stw_from_kmh_e4, stw_from_kn_e4

MAX_LEN = 82  # including CR LF


_BAD_CHAR = re.compile(rb"[^\x20-\x7e]|[$!*]")
_HEX = frozenset("0123456789ABCDEFabcdef")


def split_sentence(line: str) -> tuple[str, list[str]] | str:
    """(address, fields) of a checked sentence, or the reason it is rejected (a str)."""
    line = line.rstrip("\r\n")
    if len(line) + 2 > MAX_LEN:
        return "too_long"
    if not line.startswith("$"):
        return "framing"
    star = line.find("*")
    if star < 0:
        return "no_checksum"
    if len(line) != star + 3:
        return "framing"
    body = line[1:star]
    hh = line[star + 1 :]
    if not (hh[0] in _HEX and hh[1] in _HEX):  # two hex digits (int(.., 16) took "+F", " F", "-0")
        return "framing"
    try:
        given = int(hh, 16)
        raw = body.encode("ascii")
    except UnicodeEncodeError:
        return "framing"
    if _BAD_CHAR.search(raw) is not None:  # control characters, '$', '!', '*'
        return "framing"
    if wire.checksum(raw) != given:
        return "checksum"
    parts = body.split(",")
    return parts[0], parts[1:]


def _why(v: float | None) -> str:
    """The drop reason for a value that failed conversion: empty field, NaN/inf text, or out of range."""
    if v is None:
        return "empty"
    if v != v or v in (float("inf"), float("-inf")):
        return "nan"
    return "range"


def _num(s: str) -> float | None:
    if not s:
        return None
    try:
        return float(s)
    except ValueError:
        return None


_STEERING_ENGAGE = ("S", "H")
# HTC's commanded rudder direction with a heading to steer: the way to turn (empty: the short way)
_DIRECTIONS: dict[str, Any] = {"": lambda c: c.SET_HEADING, "R": lambda c: c.SET_HEADING_STBD,
                               "L": lambda c: c.SET_HEADING_PORT}
_STEERING_STANDBY = ("M",)


class N0183Input:
    """Feeds NMEA 0183 lines into an `InputLatch`. One instance per autopilot; `feed(line, port)`."""

    def __init__(self, latch: InputLatch, codes: Any, policy: AcceptPolicy, *, heading: bool, speed: bool,
                 rudder: bool = False, track: bool = True) -> None:
        self.latch = latch
        self.codes = codes
        self.policy = policy
        self.last_marker = -1  # lockstep tick marker seen last
        #: the lockstep tick markers seen lately, oldest first (a duplicate or a late one does not hide the
        #: newer ones from the node's marker wait, as `last_marker` alone would)
        self.markers: deque[int] = deque(maxlen=16)
        h: dict[str, Any] = {"HTC": self._htc, "ACN": self._acn}
        if heading:
            h["HDT"] = self._hdt
            h["THS"] = self._ths
            h["ROT"] = self._rot
        if speed:
            h["VHW"] = self._vhw
        if rudder:
            h["RSA"] = self._rsa
        if track:
            h["XTE"] = self._xte
            h["APB"] = self._apb
            h["RMB"] = self._rmb
        self.handlers = h
        self.apb_btk: int | None = None  # the track's bearing (True) from the last APB
        self.apb_arrival = 0

    def feed(self, line: str, port: str = "") -> None:
        r = split_sentence(line)
        if isinstance(r, str):
            self.latch.drop("n0183." + r, repr(line[:90]))
            return
        address, fields = r
        if address == TICK_MARKER:
            # 1..9 decimal digits (the C node's rule; int() took signs, spaces and underscores)
            sid = fields[0] if fields else ""
            if not 0 < len(sid) <= 9 or not sid.isascii() or not sid.isdigit():
                self.latch.drop("n0183.fields", repr(line))
                return
            self.last_marker = int(fields[0])
            self.markers.append(self.last_marker)
            return
        if len(address) != 5 or not address.isalpha() or not address.isupper():
            self.latch.drop("n0183.address", repr(line))
            return
        if address[:2] not in KNOWN_TALKERS:
            self.latch.drop("n0183.talker", repr(line))
            return
        h = self.handlers.get(address[2:])
        if h is None:
            self.latch.skipped[address[2:]] += 1
            return
        try:
            h(fields, port, line)
        except (IndexError, ValueError, OverflowError):  # missing fields, or numbers no range check foresaw
            self.latch.drop("n0183.fields", repr(line))

    # ---- sensors ----------------------------------------------------------------------------------------
    # the sensor sentences' numbers in integers (n0183_num: the C node's functions, bit for bit)
    def _hdt(self, f: list[str], port: str, line: str) -> None:
        if f[1] != "T":
            self.latch.drop("heading.reference", repr(line))
            return
        m = decimal_e4(f[0])
        if isinstance(m, str):
            self.latch.drop("heading." + m, repr(line))
        else:
            self.latch.offer_heading(heading_from_e4(m))

    def _ths(self, f: list[str], port: str, line: str) -> None:
        if f[1] != "A":
            self.latch.drop("heading.status", repr(line))
            return
        m = decimal_e4(f[0])
        if isinstance(m, str):
            self.latch.drop("heading." + m, repr(line))
        else:
            self.latch.offer_heading(heading_from_e4(m))

    def _rot(self, f: list[str], port: str, line: str) -> None:
        if f[1] != "A":
            self.latch.drop("rot.status", repr(line))
            return
        m = decimal_e4(f[0])
        if isinstance(m, str):
            self.latch.drop("rot." + m, repr(line))
        else:
            self.latch.offer_rot(rot_from_e4(m))

    def _vhw(self, f: list[str], port: str, line: str) -> None:
        m = decimal_e4(f[4])
        if m == "empty":  # no knots: km/h
            m = decimal_e4(f[6])
            if isinstance(m, str):
                self.latch.drop("stw." + m, repr(line))
            else:
                self.latch.offer_stw(stw_from_kmh_e4(m))
        elif isinstance(m, str):
            self.latch.drop("stw." + m, repr(line))
        else:
            self.latch.offer_stw(stw_from_kn_e4(m))

    def _rsa(self, f: list[str], port: str, line: str) -> None:
        if f[1] != "A":
            self.latch.drop("rudder.status", repr(line))
            return
        v = _num(f[0])
        self.latch.offer_rudder(None if v is None else wire.rudder_from_deg(v),
                                _why(v))

    # ---- the chart plotter's track (NAV mode) ------------------------------------------------------------
    def _xte_of(self, mag: str, steer: str, line: str) -> int | None:
        """The cross-track error in 0.01 m from a magnitude in NM and the direction to steer (L: the ship is
        right of the track, positive); None (dropped, counted) if invalid."""
        v = _num(mag)
        d = None if v is None else wire.dist_from_nm(v)
        if d is None or steer not in ("L", "R"):
            self.latch.drop("xte." + (_why(v) if d is None else "direction"), repr(line))
            return None
        return d if steer == "L" else -d

    def _xte(self, f: list[str], port: str, line: str) -> None:
        if f[0] != "A" or f[1] != "A":
            self.latch.drop("xte.status", repr(line))
            return
        if f[4] != "N":
            self.latch.drop("xte.units", repr(line))
            return
        x = self._xte_of(f[2], f[3], line)
        if x is not None:
            self.latch.offer_xte(x)

    def _apb(self, f: list[str], port: str, line: str) -> None:
        if f[0] != "A" or f[1] != "A":
            self.latch.drop("xte.status", repr(line))
            return
        if f[4] == "N":
            x = self._xte_of(f[2], f[3], line)
            if x is not None:
                self.latch.offer_xte(x)
        self.apb_arrival = (1 if f[5] == "A" else 0) | (2 if f[6] == "A" else 0)
        self.apb_btk = None
        if f[8] == "T":
            v = _num(f[7])
            self.apb_btk = None if v is None else wire.heading_from_deg(v)

    def _rmb(self, f: list[str], port: str, line: str) -> None:
        if f[0] != "A":
            self.latch.drop("nav.status", repr(line))
            return
        x = self._xte_of(f[1], f[2], line)
        if x is not None:
            self.latch.offer_xte(x)
        rng = _num(f[9])
        brg = _num(f[10])
        dwp = None if rng is None else wire.dist_from_nm(rng)
        bwp = None if brg is None else wire.heading_from_deg(brg)
        if dwp is None or bwp is None:
            self.latch.drop("nav." + _why(rng if dwp is None else brg), repr(line))
            return
        btk = self.apb_btk
        if btk is None and x is not None and dwp > 0 and abs(x) < dwp:
            # the track from the bearing to the destination and the cross-track error (a straight leg)
            btk = wire.heading_from_rad(bwp * wire.HEADING_RES + math.asin(x / dwp))
        arrival = self.apb_arrival | (1 if f[12] == "A" else 0)
        self.latch.offer_nav(btk, bwp, dwp, None, arrival)

    # ---- commands ---------------------------------------------------------------------------------------
    def _port_ok(self, port: str, what: str, line: str) -> bool:
        if self.policy.port_ok(port):
            return True
        self.latch.ignore_command(f"n0183.{what}", f"{line.strip()!r} on port {port!r}")
        return False

    def _htc(self, f: list[str], port: str, line: str) -> None:
        if not self._port_ok(port, "HTC", line):
            return
        c = self.codes
        off = self.latch.offer_command
        mode = f[3]
        rl = _num(f[5])
        if rl is not None:
            raw = wire.rudder_from_deg(rl)
            if raw is None or raw <= 0:
                self.latch.drop("command.range", repr(line))
            else:
                off(c.SET_RUDDER_LIMIT, raw)
        ohl = _num(f[6])
        if ohl is not None:
            raw = wire.heading_from_deg(ohl) if 0 < ohl <= 180 else None
            if raw is None:
                self.latch.drop("command.range", repr(line))
            else:
                off(c.SET_OFF_HEADING_LIMIT, raw)
        self._turn_orders(f, line)
        if mode in _STEERING_ENGAGE:
            off(c.ENGAGE, 0)
        elif mode in _STEERING_STANDBY:
            off(c.STANDBY, 0)
        hts = _num(f[9])
        if hts is not None:
            raw = wire.heading_from_deg(hts)
            dirn = f[2]
            if raw is None or dirn not in _DIRECTIONS:
                self.latch.drop("command.range", repr(line))
            else:
                off(_DIRECTIONS[dirn](c), raw)

    def _turn_orders(self, f: list[str], line: str) -> None:
        """HTC's radius (NM), rate of turn (°/min) and turn mode R/T (the presets before the mode); N or
        empty: no change."""
        c = self.codes
        off = self.latch.offer_command
        if f[7]:
            nm = _num(f[7])
            raw = None if nm is None else wire.radius_from_nm(nm)
            if raw is None:
                self.latch.drop("command.range", repr(line))
            else:
                off(c.SET_RADIUS, raw)
        if f[8]:
            v = _num(f[8])
            rot = None if v is None else wire.rot_from_deg_per_min(v)
            if rot is None or rot == 0:
                self.latch.drop("command.range", repr(line))
            else:
                off(c.SET_ROT, abs(rot))
        tm = f[4]
        if tm == "T":
            off(c.SET_TURN_MODE, c.TURN_RATE)
        elif tm == "R":
            off(c.SET_TURN_MODE, c.TURN_RADIUS)
        elif tm not in ("", "N"):
            self.latch.drop("command.range", repr(line))

    def _acn(self, f: list[str], port: str, line: str) -> None:
        if not self._port_ok(port, "ACN", line):
            return
        if f[4] == "A":
            self.latch.offer_command(self.codes.ACK, 0)
