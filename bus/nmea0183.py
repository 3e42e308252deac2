"""NMEA 0183 sentences for a heading control system: pynmea2 plus what it lacks, strict parsing, builders.

* Sentence classes pynmea2 1.19 lacks, registered with it by subclassing `pynmea2.TalkerSentence`: THS, HTC,
  HTD, ALR, ALF, ACN, HBT (field lists from ``shared/reference/nmea0183.md``).
* `parse_line(text)` -> a pynmea2 sentence, or `NmeaError` with a `reason` code (`REASONS`): the checksum is
  required and checked, 82 characters at most including CR LF, printable ASCII only, known talker and
  sentence, enough fields, every numeric field finite and in its range, every flag field one of its letters.
* `SentenceGate`: the receiver's filter. `feed(line)` returns the sentence or None; drops are counted by
  reason in `counters` and logged at most once per `log_interval` seconds per reason.
* Builders (`hdt`, `ths`, `rot`, `vhw`, `rsa`, `rmc`, `vtg`, `gga`, `gsa`, `gsv`, `htc`, `htd`, `alr`, `alf`,
  `acn`, `hbt`, `txt`, `tick_marker`) take SI values and return the sentence text with its checksum and
  without CR LF; `build` and `render` refuse anything longer than 82 characters on the wire. The sensor
  builders (`hdt`, `rot`, `vhw`, `rsa`, `rmc`, `vtg`) also format a value as a sensor measured it
  (``measured=True``: the plant's sentences, faults included; see `_measured`).
* `checksum(body)`: the one NMEA 0183 checksum of the bus side (the firmware HAL has its own, for the C port,
  in `firmware/hal/wire.py`).
* `to_si(sentence)`: engineering units (rad, rad/s, m/s, degrees for latitude and longitude). NMEA 0183
  carries degrees, knots and **degrees per minute** for rate of turn; "-" means port for ROT and RSA.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Final

import pynmea2

from bus.nmea0183_text import checksum as checksum
from bus.nmea0183_text import deg360 as _deg360
from bus.nmea0183_text import hdt_measured as _hdt_measured
from bus.nmea0183_text import hhmmss as _hhmmss
from bus.nmea0183_text import latlon as _latlon
from bus.nmea0183_text import line as _line
from bus.nmea0183_text import measured as _measured
from bus.nmea0183_text import measured_heading as _measured_heading
from bus.nmea0183_text import num as _num
from bus.nmea0183_text import rot_measured as _rot_measured

__all__ = [
    "NmeaError",
    "REASONS",
    "KNOWN_TALKERS",
    "MAX_LENGTH",
    "checksum",
    "KNOT",
    "KN_PER_M_S",
    "KMH_PER_KN",
    "NM",
    "TICK_MARKER",
    "NAV_SETTINGS",
    "parse_line",
    "build",
    "render",
    "to_si",
    "SentenceGate",
    "hdt",
    "ths",
    "rot",
    "vhw",
    "rsa",
    "rmc",
    "vtg",
    "gga",
    "gsa",
    "gsv",
    "htc",
    "htd",
    "alr",
    "alf",
    "acn",
    "hbt",
    "txt",
    "xte",
    "apb",
    "rmb",
    "rte",
    "wpl",
    "tick_marker",
    "nav_settings",
    "THS",
    "HTC",
    "HTD",
    "ALR",
    "ALF",
    "ACN",
    "HBT",
]

log = logging.getLogger(__name__)

MAX_LENGTH: Final = 82  #: characters on the wire, "$" to LF included
NM: Final = 1852.0  #: metres per nautical mile
KNOT: Final = NM / 3600.0  #: m/s per knot (the project's one knot: NMEA 0183 carries knots)
KN_PER_M_S: Final = 3600.0 / NM  #: knots per m/s (what the sensor builders multiply by)
KMH_PER_KN: Final = NM / 1000.0  #: km/h per knot (1.852)
DEG: Final = math.pi / 180.0
#: the stand's proprietary lockstep tick marker ``$PSSTK,<SID of the tick's 126992>*hh`` (docs/nodes.md)
TICK_MARKER: Final = "PSSTK"
#: the stand's proprietary NAV settings ``$PSSTN,<xte limit m>,<lookahead m>*hh`` (bridge panel -> autopilot;
#: an empty field: no change; lookahead 0: automatic), NMEA 0183's twin of 65301 commands 4 and 5
NAV_SETTINGS: Final = "PSSTN"

# --- sentences pynmea2 lacks -------------------------------------------------------------------------------


class THS(pynmea2.TalkerSentence):  # type: ignore[misc]
    """True heading and status."""

    fields = (("Heading true", "heading", float), ("Mode indicator", "mode"))


class _HeadingControl(pynmea2.TalkerSentence):  # type: ignore[misc]
    pass


_HTC_FIELDS: tuple[tuple[str, ...] | tuple[str, str, type], ...] = (
    ("Override", "override"),
    ("Commanded rudder angle", "rudder_angle", float),
    ("Commanded rudder direction", "rudder_direction"),
    ("Selected steering mode", "steering_mode"),
    ("Turn mode", "turn_mode"),
    ("Commanded rudder limit", "rudder_limit", float),
    ("Commanded off-heading limit", "off_heading_limit", float),
    ("Commanded radius of turn", "radius_of_turn", float),
    ("Commanded rate of turn", "rate_of_turn", float),
    ("Commanded heading-to-steer", "heading_to_steer", float),
    ("Commanded off-track limit", "off_track_limit", float),
    ("Commanded track", "track", float),
    ("Heading reference in use", "heading_reference"),
)


class HTC(pynmea2.TalkerSentence):  # type: ignore[misc]
    """Heading/track control command (to the autopilot)."""

    fields = _HTC_FIELDS


class HTD(pynmea2.TalkerSentence):  # type: ignore[misc]
    """Heading/track control data (from the autopilot)."""

    fields = _HTC_FIELDS + (
        ("Rudder status", "rudder_status"),
        ("Off-heading status", "off_heading_status"),
        ("Off-track status", "off_track_status"),
        ("Vessel heading", "vessel_heading", float),
    )


class ALR(pynmea2.TalkerSentence):  # type: ignore[misc]
    """Set alarm state (legacy alerts)."""

    fields = (
        ("Time of alarm condition change", "timestamp"),
        ("Alarm identifier", "alarm_id"),
        ("Alarm condition", "condition"),
        ("Alarm acknowledge state", "ack_state"),
        ("Alarm text", "text"),
    )


class ALF(pynmea2.TalkerSentence):  # type: ignore[misc]
    """Alert sentence (bridge alert management)."""

    fields = (
        ("Total number of sentences", "num_sentences"),
        ("Sentence number", "sentence_num"),
        ("Sequential message identifier", "seq_id"),
        ("Time of last change", "timestamp"),
        ("Alert category", "category"),
        ("Alert priority", "priority"),
        ("Alert state", "state"),
        ("Manufacturer mnemonic", "manufacturer"),
        ("Alert identifier", "alert_id"),
        ("Alert instance", "instance"),
        ("Revision counter", "revision"),
        ("Escalation counter", "escalation"),
        ("Alert text", "text"),
    )


class ACN(pynmea2.TalkerSentence):  # type: ignore[misc]
    """Alert command (acknowledge, silence, ...)."""

    fields = (
        ("Time", "timestamp"),
        ("Manufacturer mnemonic", "manufacturer"),
        ("Alert identifier", "alert_id"),
        ("Alert instance", "instance"),
        ("Alert command", "command"),
        ("Sentence status", "status"),
    )


class HBT(pynmea2.TalkerSentence):  # type: ignore[misc]
    """Heartbeat supervision."""

    fields = (
        ("Repeat interval", "interval", float),
        ("Equipment status", "status"),
        ("Sequential sequence identifier", "seq_id"),
    )


# --- rules ---------------------------------------------------------------------------------------------

REASONS: Final = (
    "empty",
    "too_long",
    "binary",
    "no_start",
    "checksum_missing",
    "checksum_wrong",
    "truncated",
    "malformed",
    "unknown_talker",
    "unknown_sentence",
    "bad_field",
    "out_of_range",
)

KNOWN_TALKERS: Final = frozenset(
    "AG AP BD CD CR CS CT CV CX DE DF EC EI EP ER GA GB GI GL GN GP GQ HC HE HN II IN LC RA RC SD SN SS TI "
    "UP VD VM VW VR WI YX ZA ZC ZQ ZV".split()
)


class NmeaError(ValueError):
    """A sentence that is not accepted; `reason` is one of `REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason


# per sentence: minimum field count, numeric ranges {index: (lo, hi)}, flag letters {index: allowed}
_Num = dict[int, tuple[float, float]]
_Flags = dict[int, str]
_HTC_NUM: _Num = {
    1: (-90, 90),
    5: (0, 90),
    6: (0, 180),
    7: (0, 1000),
    8: (-3600, 3600),
    9: (0, 360),
    10: (0, 1000),
    11: (0, 360),
}
_HTC_FLAGS: _Flags = {0: "AV", 2: "LR", 3: "MSHTR", 4: "RTN", 12: "TM"}
#: NMEA 0183 mode indicator: autonomous, differential, estimated, manual, simulator, not valid
_MODES: Final = "ADEMSN"
_RULES: dict[str, tuple[int, _Num, _Flags]] = {
    "HDT": (2, {0: (0, 360)}, {1: "T"}),
    "THS": (2, {0: (0, 360)}, {1: "AEMSV"}),
    "HDG": (1, {0: (0, 360), 1: (0, 180), 3: (0, 180)}, {2: "EW", 4: "EW"}),
    "HDM": (1, {0: (0, 360)}, {1: "M"}),
    "ROT": (2, {0: (-3600, 3600)}, {1: "AV"}),
    "VHW": (6, {0: (0, 360), 2: (0, 360), 4: (-50, 100), 6: (-93, 185)}, {1: "T", 3: "M", 5: "N", 7: "K"}),
    "RSA": (2, {0: (-90, 90), 2: (-90, 90)}, {1: "AV", 3: "AV"}),
    "RMC": (
        9,
        {6: (0, 200), 7: (0, 360), 9: (0, 180)},
        {1: "AV", 3: "NS", 5: "EW", 10: "EW", 11: "ADEFMNPRS"},
    ),
    "VTG": (4, {0: (0, 360), 2: (0, 360), 4: (0, 200), 6: (0, 371)}, {1: "T", 3: "M", 5: "N", 7: "K"}),
    "HTC": (13, _HTC_NUM, _HTC_FLAGS),
    "HTD": (17, {**_HTC_NUM, 16: (0, 360)}, {**_HTC_FLAGS, 13: "AV", 14: "AV", 15: "AV"}),
    "ALR": (5, {1: (0, 999)}, {2: "AV", 3: "AV"}),
    "ALF": (
        13,
        {0: (1, 2), 1: (1, 2), 2: (0, 9), 9: (0, 999999), 10: (0, 99), 11: (0, 9)},
        {4: "ABC", 5: "EAWC", 6: "ASNOUV"},
    ),
    "ACN": (5, {3: (0, 999999)}, {4: "AQOS", 5: "C"}),
    "HBT": (3, {0: (0, 999), 2: (0, 9)}, {1: "AV"}),
    "TXT": (4, {0: (1, 99), 1: (1, 99), 2: (0, 99)}, {}),
    # track control (issue 19): what a chart plotter sends an autopilot; the mode indicator (NMEA 2.3+) is
    # optional, N = data not valid
    "XTE": (5, {2: (0, 9999)}, {0: "AV", 1: "AV", 3: "LR", 4: "NK", 5: _MODES}),
    "APB": (
        14,
        {2: (0, 9999), 7: (0, 360), 10: (0, 360), 12: (0, 360)},
        {0: "AV", 1: "AV", 3: "LR", 4: "NK", 5: "AV", 6: "AV", 8: "MT", 11: "MT", 13: "MT", 14: _MODES},
    ),
    "RMB": (
        13,
        {1: (0, 9999), 9: (0, 99999), 10: (0, 360), 11: (-999, 999)},
        {0: "AV", 2: "LR", 6: "NS", 8: "EW", 12: "AV", 13: _MODES},
    ),
    "RTE": (4, {0: (1, 99), 1: (1, 99)}, {2: "cw"}),
    "WPL": (5, {}, {1: "NS", 3: "EW"}),
}
#: where each sentence has a latitude / longitude (ddmm.mm / dddmm.mm): {formatter: ((index, limit), ...)}
_LATLON: dict[str, tuple[tuple[int, float], ...]] = {
    "RMC": ((2, 90.0), (4, 180.0)),
    "RMB": ((5, 90.0), (7, 180.0)),
    "WPL": ((0, 90.0), (2, 180.0)),
}
#: sentences the project handles (the others pynmea2 knows are accepted only if a gate asks for them)
PROJECT_SENTENCES: Final = frozenset(_RULES)


def _is_hex2(s: str) -> bool:
    return len(s) == 2 and all(c in "0123456789ABCDEFabcdef" for c in s)


def _check_fields(formatter: str, data: Sequence[str]) -> None:
    rule = _RULES.get(formatter)
    if rule is None:
        return
    nmin, nums, flags = rule
    if len(data) < nmin:
        raise NmeaError("truncated", f"{formatter} has {len(data)} fields, at least {nmin} expected")
    for i, (lo, hi) in nums.items():
        if i >= len(data) or data[i] == "":
            continue
        try:
            v = float(data[i])
        except ValueError:
            raise NmeaError("bad_field", f"{formatter} field {i + 1} {data[i]!r} is not a number") from None
        if not math.isfinite(v):
            raise NmeaError("bad_field", f"{formatter} field {i + 1} {data[i]!r} is not finite")
        if not lo <= v <= hi:
            raise NmeaError("out_of_range", f"{formatter} field {i + 1} = {data[i]} outside {lo:g}..{hi:g}")
    for i, letters in flags.items():
        if i >= len(data) or data[i] == "":
            continue
        if len(data[i]) != 1 or data[i] not in letters:
            raise NmeaError(
                "out_of_range", f"{formatter} field {i + 1} = {data[i]!r}, expected one of {letters}"
            )
    for i, limit in _LATLON.get(formatter, ()):
        _check_latlon(formatter, data, i, limit)


def _check_latlon(formatter: str, data: Sequence[str], i: int, limit: float) -> None:
    s = data[i] if i < len(data) else ""
    if s == "":
        return
    try:
        v = float(s)
    except ValueError:
        raise NmeaError("bad_field", f"{formatter} field {i + 1} {s!r} is not a number") from None
    if not math.isfinite(v) or v < 0:
        raise NmeaError("bad_field", f"{formatter} field {i + 1} {s!r} is not a position")
    deg, minutes = divmod(v, 100.0)
    if minutes >= 60.0 or deg + minutes / 60.0 > limit:
        raise NmeaError("out_of_range", f"{formatter} field {i + 1} = {s} is not a latitude/longitude")


def parse_line(
    text: str | bytes,
    *,
    require_checksum: bool = True,
    talkers: Iterable[str] | None = KNOWN_TALKERS,
    sentences: Iterable[str] | None = None,
) -> Any:
    """Parse one sentence (CR LF optional). `talkers=None` accepts any talker; `sentences` limits formatters
    (default: every sentence pynmea2 or this module knows). Returns the pynmea2 sentence object."""
    if isinstance(text, bytes | bytearray):
        if not text.isascii():
            raise NmeaError("binary", f"non-ASCII bytes in {bytes(text[:40])!r}")
        text = text.decode("ascii")
    line = text.rstrip("\r\n")
    if not line.strip():
        raise NmeaError("empty", "empty line")
    if len(line) + 2 > MAX_LENGTH:
        raise NmeaError("too_long", f"{len(line) + 2} characters (at most {MAX_LENGTH} with CR LF)")
    if not (line.isascii() and line.isprintable()):
        raise NmeaError("binary", f"control or non-ASCII characters in {line[:40]!r}")
    if line[0] not in "$!":
        raise NmeaError("no_start", f"no '$' or '!' at the start of {line[:40]!r}")
    star = line.find("*")
    if star < 0:
        if require_checksum:
            raise NmeaError("checksum_missing", f"no checksum in {line[:40]!r}")
        body = line[1:]
    else:
        tail = line[star + 1 :]
        if len(tail) < 2:
            raise NmeaError("truncated", f"checksum cut short in {line[-20:]!r}")
        if not _is_hex2(tail):
            raise NmeaError("malformed", f"bad checksum field {tail!r}")
        body = line[1:star]
        if int(tail, 16) != checksum(body):
            raise NmeaError("checksum_wrong", f"checksum {tail.upper()}, computed {checksum(body):02X}")
    if "*" in body or "$" in body or "!" in body[1:]:
        raise NmeaError("malformed", f"reserved character inside {line[:40]!r}")
    head, _, rest = body.partition(",")
    if head.startswith("P"):
        raise NmeaError("unknown_sentence", f"proprietary sentence {head}")
    if len(head) != 5 or not head.isalnum():
        raise NmeaError("malformed", f"bad address field {head!r}")
    talker, formatter = head[:2].upper(), head[2:].upper()
    if talkers is not None and talker not in (
        talkers if isinstance(talkers, set | frozenset) else set(talkers)
    ):
        raise NmeaError("unknown_talker", f"talker {talker!r} in {head}")
    allowed: set[str] | frozenset[str] | None
    if sentences is None or isinstance(sentences, set | frozenset):
        allowed = sentences
    else:
        allowed = set(sentences)
    cls = pynmea2.TalkerSentence.sentence_types.get(formatter)
    if cls is None or (allowed is not None and formatter not in allowed):
        raise NmeaError("unknown_sentence", f"sentence {formatter!r}")
    data = rest.split(",") if rest or "," in body else []
    _check_fields(formatter, data)
    return cls(talker, formatter, data)


def render(sentence: Any) -> str:
    """The sentence's text with "$" and checksum, no CR LF; NmeaError if longer than 82 with CR LF."""
    body = ",".join([sentence.talker + sentence.sentence_type, *map(str, sentence.data)])
    line = f"${body}*{checksum(body):02X}"
    if len(line) + 2 > MAX_LENGTH:
        raise NmeaError("too_long", f"{len(line) + 2} characters (at most {MAX_LENGTH} with CR LF)")
    return line


def build(talker: str, formatter: str, fields: Sequence[object]) -> str:
    """``$TTFFF,f1,f2,...*HH`` (None -> empty field); checked against the rules of `parse_line`."""
    if len(talker) != 2 or len(formatter) != 3 or not (talker + formatter).isalnum():
        raise ValueError(f"bad address {talker}{formatter}")
    data = ["" if f is None else str(f) for f in fields]
    for f in data:
        if any(c in f for c in "$!*,\\^~\r\n"):
            raise ValueError(f"reserved character in field {f!r}")
    _check_fields(formatter, data)
    body = ",".join([talker + formatter, *data])
    line = f"${body}*{checksum(body):02X}"
    if len(line) + 2 > MAX_LENGTH:
        raise NmeaError("too_long", f"{len(line) + 2} characters (at most {MAX_LENGTH} with CR LF)")
    return line


# --- builders from SI values -------------------------------------------------------------------------------


def hdt(heading: float, talker: str = "HE", *, measured: bool = False) -> str:
    """``$HEHDT,x.xx,T``; heading in rad true. `measured`: as the gyro measured it (`_measured_heading`)."""
    if measured:
        return _hdt_measured(heading, talker)
    return build(talker, "HDT", [_deg360(heading), "T"])


def ths(heading: float | None, mode: str = "A", talker: str = "HE") -> str:
    return build(talker, "THS", [_deg360(heading), mode if heading is not None else "V"])


def rot(rate: float | None, talker: str = "HE", *, measured: bool = False) -> str:
    """``$HEROT,x.x,A``; rate in rad/s (positive: bow to starboard), sent in degrees per minute.
    `measured`: as measured (`_measured`), status A."""
    if measured:
        return _rot_measured(rate, talker)
    if rate is None or not math.isfinite(rate):
        return build(talker, "ROT", [None, "V"])
    return build(talker, "ROT", [_num(math.degrees(rate) * 60.0, 2), "A"])


def vhw(
    stw: float | None, heading: float | None = None, talker: str = "VW", *, measured: bool = False
) -> str:
    """``$VWVHW,h,T,,M,x.xx,N,x.xx,K``; speed through water in m/s, optional heading in rad.
    `measured`: the speed as measured (`_measured`)."""
    kn = None if stw is None else stw * KN_PER_M_S
    kmh = None if stw is None else stw * 3.6
    if measured:
        return _line(talker + "VHW", ("" if heading is None else _measured_heading(heading, 1), "T", "", "M",
                                      _measured(kn, 2) or "", "N", _measured(kmh, 2) or "", "K"))
    return build(talker, "VHW", [_deg360(heading, 1), "T", None, "M", _num(kn, 2), "N", _num(kmh, 2), "K"])


def rsa(starboard: float | None, port: float | None = None, talker: str = "AG", *,
        measured: bool = False) -> str:
    """``$AGRSA,x.x,A,,V``; rudder angles in rad, positive = to starboard. `measured`: the starboard angle as
    measured (`_measured`), status A; no port rudder."""
    if measured:
        a = _measured(None if starboard is None else math.degrees(starboard), 1)
        return _line(talker + "RSA", (a or "", "A" if a is not None else "V", "", "V"))
    s = None if starboard is None or not math.isfinite(starboard) else math.degrees(starboard)
    p = None if port is None or not math.isfinite(port) else math.degrees(port)
    return build(
        talker, "RSA", [_num(s, 1), "A" if s is not None else "V", _num(p, 1), "A" if p is not None else "V"]
    )


def rmc(
    t: float,
    lat: float,
    lon: float,
    sog: float | None,
    cog: float | None,
    date: tuple[int, int, int] = (2026, 1, 1),
    valid: bool = True,
    talker: str = "GP",
    *,
    mode: str | None = None,
    measured: bool = False,
) -> str:
    """``$GPRMC``: time of day `t` (s since midnight UTC, or any epoch time), lat/lon (deg), SOG (m/s), COG
    (rad), date (year, month, day). `mode`: the mode indicator (default A if `valid`, else N).

    `measured`: as the receiver measured it: SOG and COG as `_measured`, a non-finite position as empty
    fields with status V (`valid` is then ignored), minutes that round to 60 not carried into the degrees."""
    y, mo, d = date
    if measured:
        if lat == lat and lon == lon:
            la, ns = _latlon(lat, 2, "N", "S", carry=False)
            lo, ew = _latlon(lon, 3, "E", "W", carry=False)
            status = "A"
        else:
            la = ns = lo = ew = ""
            status = "V"
        kn = _measured(None if sog is None else sog * KN_PER_M_S, 2) or ""
        course = _measured(None if cog is None else math.degrees(cog), 1) or ""
        day = f"{d:02d}{mo:02d}{y % 100:02d}"
        mode = mode or ("A" if status == "A" else "N")
        return _line(talker + "RMC", (_hhmmss(t), status, la, ns, lo, ew, kn, course, day, "", "", mode))
    la, ns = _latlon(lat, 2, "N", "S")
    lo, ew = _latlon(lon, 3, "E", "W")
    return build(
        talker,
        "RMC",
        [
            _hhmmss(t),
            "A" if valid else "V",
            la,
            ns,
            lo,
            ew,
            _num(None if sog is None else sog * KN_PER_M_S, 2),
            _deg360(cog, 1),
            f"{d:02d}{mo:02d}{y % 100:02d}",
            None,
            None,
            mode or ("A" if valid else "N"),
        ],
    )


def vtg(cog: float | None, sog: float | None, talker: str = "GP", *, measured: bool = False) -> str:
    """``$GPVTG,c,T,,M,s,N,k,K,A``; COG rad true, SOG m/s. `measured`: both as `_measured`."""
    kn = None if sog is None else sog * KN_PER_M_S
    kmh = None if sog is None else sog * 3.6
    if measured:
        return _line(talker + "VTG", (_measured(None if cog is None else math.degrees(cog), 1) or "", "T", "",
                                      "M", _measured(kn, 2) or "", "N", _measured(kmh, 2) or "", "K", "A"))
    return build(
        talker,
        "VTG",
        [
            _deg360(cog, 1),
            "T",
            None,
            "M",
            _num(kn, 2),
            "N",
            _num(kmh, 2),
            "K",
            "A",
        ],
    )


def gga(
    t: float,
    lat: float,
    lon: float,
    quality: int = 1,
    satellites: int = 10,
    hdop: float | None = 0.9,
    altitude: float | None = 0.0,
    geoid_separation: float | None = 0.0,
    talker: str = "GP",
) -> str:
    """``$GPGGA``: time of day `t` (s since midnight UTC, or any epoch time), lat/lon (deg), fix quality
    (0 invalid, 1 GPS, 2 DGPS, ...), satellites in use, HDOP, antenna altitude above mean sea level (m) and
    geoid separation (m). A non-finite position, or quality 0, gives empty position fields and quality 0
    (gpsd then reports no fix). Unchecked, as the receiver measured it (a spiked position goes out as is;
    minutes that round to 60 are not carried, as in `rmc(measured=True)`)."""
    if quality <= 0 or not (math.isfinite(lat) and math.isfinite(lon)):
        return _line(talker + "GGA", (_hhmmss(t), "", "", "", "", "0", "00", "", "", "M", "", "M", "", ""))
    la, ns = _latlon(lat, 2, "N", "S", carry=False)
    lo, ew = _latlon(lon, 3, "E", "W", carry=False)
    return _line(talker + "GGA", (_hhmmss(t), la, ns, lo, ew, str(int(quality)), f"{int(satellites):02d}",
                                  _num(hdop, 1) or "", _num(altitude, 1) or "", "M",
                                  _num(geoid_separation, 1) or "", "M", "", ""))


def gsa(
    fix: int,
    prns: Sequence[int] = (),
    pdop: float | None = None,
    hdop: float | None = None,
    vdop: float | None = None,
    mode: str = "A",
    talker: str = "GP",
) -> str:
    """``$GPGSA``: selection mode (A automatic, M manual), fix type (1 none, 2 2D, 3 3D), the PRNs of up to 12
    satellites used, PDOP, HDOP, VDOP. gpsd takes its 2D/3D fix mode from here."""
    sats = [f"{p:02d}" for p in list(prns)[:12]]
    sats += [""] * (12 - len(sats))
    if fix <= 1:
        return _line(talker + "GSA", (mode, "1", *([""] * 12), "", "", ""))
    return _line(talker + "GSA", (mode, str(int(fix)), *sats, _num(pdop, 1) or "", _num(hdop, 1) or "",
                                  _num(vdop, 1) or ""))


def gsv(satellites: Sequence[tuple[int, float, float, float]], talker: str = "GP") -> list[str]:
    """``$GPGSV``: the satellites in view, (PRN, elevation deg, azimuth deg true, SNR dB-Hz) each, four per
    sentence (as many sentences as needed, at most 9). gpsd reports its SKY (nSat, uSat, HDOP) from them."""
    sats = list(satellites)[:36]
    n = max(1, (len(sats) + 3) // 4)
    out = []
    for i in range(n):
        fields = [str(n), str(i + 1), f"{len(sats):02d}"]
        for prn, el, az, snr in sats[4 * i : 4 * i + 4]:
            fields += [f"{int(prn):02d}", f"{round(el):02d}", f"{round(az) % 360:03d}", f"{round(snr):02d}"]
        out.append(_line(talker + "GSV", fields))
    return out


def tick_marker(sid: int) -> str:
    """The lockstep tick marker ``$PSSTK,<sid>*hh`` (proprietary: `parse_line` refuses it; the HAL reads
    it)."""
    return _line(TICK_MARKER, (str(sid),))


def nav_settings(xte_limit_m: int | None, lookahead_m: int | None) -> str:
    """NAV's settings ``$PSSTN,<xte limit>,<lookahead>*hh`` (whole metres; None: the field empty, no change;
    proprietary: `parse_line` refuses it, the autopilot's HAL reads it)."""
    def f(v: int | None) -> str:
        return "" if v is None else str(int(v))
    return _line(NAV_SETTINGS, (f(xte_limit_m), f(lookahead_m)))


def _htc_fields(
    *,
    mode: str | None,
    override: bool = False,
    rudder: float | None = None,
    turn_mode: str | None = "N",
    rudder_limit: float | None = None,
    off_heading_limit: float | None = None,
    radius: float | None = None,
    rate: float | None = None,
    heading_to_steer: float | None = None,
    off_track_limit: float | None = None,
    track: float | None = None,
    reference: str = "T",
    direction: str | None = None,
) -> list[object]:
    if mode is not None and (mode not in "MSHTR" or len(mode) != 1):
        raise ValueError(f"steering mode {mode!r} not one of M, S, H, T, R")
    if direction is not None and direction not in ("L", "R"):
        raise ValueError(f"commanded rudder direction {direction!r} not L or R")
    r_deg = None if rudder is None else math.degrees(rudder)
    if direction is None and r_deg is not None:
        direction = "R" if r_deg >= 0 else "L"
    return [
        "A" if override else "V",
        _num(None if r_deg is None else abs(r_deg), 1),
        direction,
        mode,
        turn_mode,
        _num(None if rudder_limit is None else math.degrees(rudder_limit), 1),
        _num(None if off_heading_limit is None else math.degrees(off_heading_limit), 1),
        _num(None if radius is None else radius / NM, 3),
        _num(None if rate is None else math.degrees(rate) * 60.0, 1),
        _deg360(heading_to_steer, 1),
        _num(None if off_track_limit is None else off_track_limit / NM, 3),
        _deg360(track, 1),
        reference,
    ]


def htc(*, mode: str | None, talker: str = "II", **kw: Any) -> str:
    """Heading/track control command. `mode`: M manual, S stand-alone, H heading control, T track, R rudder,
    None (empty: no change); keywords in SI: rudder, rudder_limit, off_heading_limit, rate (rad/s),
    heading_to_steer, track (rad), radius, off_track_limit (m), override (bool), turn_mode (R radius, T rate,
    N; None: empty), reference, direction (the commanded rudder direction L / R: the way to turn to the
    heading to steer; else the sign of `rudder`). A field left out (None) is empty: the autopilot reads it as
    "no change"."""
    return build(talker, "HTC", _htc_fields(mode=mode, **kw))


def htd(
    *,
    mode: str,
    rudder_exceeded: bool = False,
    off_heading_exceeded: bool = False,
    off_track_exceeded: bool | None = None,
    vessel_heading: float | None = None,
    talker: str = "AG",
    **kw: Any,
) -> str:
    """Heading/track control data, from the autopilot (the HTC fields plus status flags and heading)."""
    flags: list[object] = [
        "V" if rudder_exceeded else "A",
        "V" if off_heading_exceeded else "A",
        None if off_track_exceeded is None else ("V" if off_track_exceeded else "A"),
        _deg360(vessel_heading, 1),
    ]
    return build(talker, "HTD", _htc_fields(mode=mode, **kw) + flags)


def alr(t: float, alarm_id: int, active: bool, acknowledged: bool, text: str, talker: str = "AG") -> str:
    return build(
        talker,
        "ALR",
        [_hhmmss(t), f"{alarm_id:03d}", "A" if active else "V", "A" if acknowledged else "V", text],
    )


def alf(
    t: float,
    alert_id: int,
    text: str,
    *,
    state: str = "V",
    priority: str = "W",
    category: str = "B",
    instance: int = 1,
    revision: int = 1,
    escalation: int = 0,
    seq_id: int = 0,
    manufacturer: str = "",
    talker: str = "AG",
) -> str:
    return build(
        talker,
        "ALF",
        [
            1,
            1,
            seq_id,
            _hhmmss(t),
            category,
            priority,
            state,
            manufacturer or None,
            alert_id,
            instance,
            revision,
            escalation,
            text,
        ],
    )


def acn(
    t: float,
    alert_id: int | None,
    command: str = "A",
    instance: int | None = 1,
    manufacturer: str = "",
    talker: str = "II",
) -> str:
    """Alert command (`command` A = acknowledge); `alert_id` and `instance` None: every alert."""
    return build(talker, "ACN", [_hhmmss(t), manufacturer or None, alert_id, instance, command, "C"])


def hbt(interval: float, ok: bool, seq: int, talker: str = "AG") -> str:
    return build(talker, "HBT", [_num(interval, 1), "A" if ok else "V", seq % 10])


def txt(text: str, talker: str = "AG", ident: int = 1) -> str:
    return build(talker, "TXT", ["01", "01", f"{ident:02d}", text])


# --- track control: what a chart plotter sends (issue 19) --------------------------------------------------
#
# Cross-track error in SI: metres, positive when the vessel is to starboard of the track (it must steer to
# port, "L"), as NMEA 2000 129283 and Signal K's crossTrackError. On the wire: the magnitude in nautical miles
# (three decimals: 1.852 m) and the direction to steer. Bearings in rad true. `valid` False: status V and
# mode N (the data must not be steered by).


def _xte_fields(xte: float | None) -> tuple[str | None, str | None]:
    if xte is None or not math.isfinite(xte):
        return None, None
    return _num(abs(xte) / NM, 3), "L" if xte > 0 else "R"


def _check_id(ident: str) -> str:
    if not ident.isascii() or not ident.isprintable() or any(c in ident for c in "$!*,\\^~"):
        raise ValueError(f"waypoint or route id {ident!r} has a reserved character")
    return ident


def xte(xte_m: float | None, *, valid: bool = True, mode: str = "A", talker: str = "GP") -> str:
    """``$GPXTE,A,A,x.xxx,L,N,A``: cross-track error (m, positive = to starboard of the track, steer L)."""
    mag, steer = _xte_fields(xte_m)
    ok = valid and mag is not None
    status = "A" if ok else "V"
    return build(talker, "XTE", [status, status, mag, steer, "N", mode if ok else "N"])


def apb(
    xte_m: float | None,
    *,
    arrived: bool,
    perpendicular: bool,
    bearing_origin_dest: float | None,
    dest_id: str,
    bearing_to_dest: float | None,
    heading_to_steer: float | None,
    valid: bool = True,
    mode: str = "A",
    talker: str = "GP",
) -> str:
    """``$GPAPB``: autopilot sentence B: cross-track error (m), arrival circle entered, perpendicular
    passed, bearing origin -> destination, destination id, bearing present position -> destination and the
    heading to steer to it (rad true)."""
    mag, steer = _xte_fields(xte_m)
    ok = valid and mag is not None
    return build(talker, "APB", [
        "A" if ok else "V", "A" if ok else "V", mag, steer, "N",
        "A" if arrived else "V", "A" if perpendicular else "V",
        _deg360(bearing_origin_dest, 1), "T", _check_id(dest_id),
        _deg360(bearing_to_dest, 1), "T", _deg360(heading_to_steer, 1), "T", mode if ok else "N",
    ])


def rmb(
    xte_m: float | None,
    *,
    origin_id: str,
    dest_id: str,
    dest_lat: float,
    dest_lon: float,
    range_m: float | None,
    bearing_to_dest: float | None,
    closing_velocity: float | None,
    arrived: bool,
    valid: bool = True,
    mode: str = "A",
    talker: str = "GP",
) -> str:
    """``$GPRMB``: recommended minimum navigation information: cross-track error (m; the magnitude at most
    9.99 nm), origin and destination ids, the destination (deg), range (m), true bearing (rad) and closing
    velocity (m/s) to it, arrival (circle entered or perpendicular passed)."""
    mag, steer = _xte_fields(xte_m)
    if mag is not None and float(mag) > 9.99:
        mag = "9.99"
    ok = valid and mag is not None
    la, ns = _latlon(dest_lat, 2, "N", "S")
    lo, ew = _latlon(dest_lon, 3, "E", "W")
    rng = None if range_m is None else min(range_m / NM, 999.9)
    return build(talker, "RMB", [
        "A" if ok else "V", mag, steer, _check_id(origin_id), _check_id(dest_id), la, ns, lo, ew,
        _num(rng, 1), _deg360(bearing_to_dest, 1),
        _num(None if closing_velocity is None else closing_velocity * KN_PER_M_S, 1),
        "A" if arrived else "V", mode if ok else "N",
    ])


def rte(
    route_id: str, waypoint_ids: Sequence[str], *, working: bool = False, talker: str = "GP"
) -> list[str]:
    """``$GPRTE``: the route's waypoint ids, as many sentences as 82 characters need (at most 99).
    `working`: "w" (the first id is the origin, the second the destination), else "c" (the complete
    route)."""
    ids = [_check_id(w) for w in waypoint_ids]
    rid = _check_id(route_id)
    # "$GPRTE,nn,nn,c,<route>" + ",<id>"... + "*hh" + CR LF within 82
    room = MAX_LENGTH - len(f"$GPRTE,99,99,c,{rid}*hh") - 2
    groups: list[list[str]] = [[]]
    used = 0
    for w in ids:
        if len(w) + 1 > room:
            raise ValueError(f"waypoint id {w!r} too long for RTE")
        if used + len(w) + 1 > room:
            groups.append([])
            used = 0
        groups[-1].append(w)
        used += len(w) + 1
    if len(groups) > 99:
        raise ValueError(f"route {route_id!r} needs {len(groups)} RTE sentences, at most 99")
    n = len(groups)
    return [build(talker, "RTE", [str(n), str(i + 1), "w" if working else "c", rid, *g])
            for i, g in enumerate(groups)]


def wpl(lat: float, lon: float, wp_id: str, talker: str = "GP") -> str:
    """``$GPWPL,llll.llll,a,yyyyy.yyyy,a,c--c``: a waypoint's position (deg) and id."""
    la, ns = _latlon(lat, 2, "N", "S")
    lo, ew = _latlon(lon, 3, "E", "W")
    return build(talker, "WPL", [la, ns, lo, ew, _check_id(wp_id)])


# --- engineering units ------------------------------------------------------------------------------------


def _f(data: Sequence[str], i: int) -> float | None:
    if i >= len(data) or data[i] == "":
        return None
    try:
        v = float(data[i])
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _s(data: Sequence[str], i: int) -> str | None:
    return data[i] if i < len(data) and data[i] != "" else None


def _rad(deg: float | None) -> float | None:
    return None if deg is None else deg * DEG


def _htc_si(d: Sequence[str]) -> dict[str, Any]:
    ang = _f(d, 1)
    direction = _s(d, 2)
    rudder = (
        None
        if ang is None
        else (-abs(ang) if direction == "L" else abs(ang) if direction == "R" else ang) * DEG
    )
    rate = _f(d, 8)
    radius = _f(d, 7)
    off_track = _f(d, 10)
    return {
        "override": _s(d, 0) == "A",
        "rudder": rudder,
        "mode": _s(d, 3),
        "turn_mode": _s(d, 4),
        "rudder_limit": _rad(_f(d, 5)),
        "off_heading_limit": _rad(_f(d, 6)),
        "radius": None if radius is None else radius * NM,
        "rate": None if rate is None else rate * DEG / 60.0,
        "heading_to_steer": _rad(_f(d, 9)),
        "off_track_limit": None if off_track is None else off_track * NM,
        "track": _rad(_f(d, 11)),
        "reference": _s(d, 12),
    }


def _latlon_si(s: str | None, hemi: str | None, neg: str) -> float | None:
    if s is None:
        return None
    v = float(s)
    deg, minutes = divmod(v, 100.0)
    out = deg + minutes / 60.0
    return -out if hemi == neg else out


def _xte_si(mag: float | None, steer: str | None, unit: str | None) -> float | None:
    """Cross-track error in m, positive = to starboard of the track ("L": steer to port)."""
    if mag is None or steer not in ("L", "R"):
        return None
    m = mag * (1000.0 if unit == "K" else NM)
    return m if steer == "L" else -m


def _speed_si(kn: float | None, kmh: float | None) -> float | None:
    if kn is not None:
        return kn * KNOT
    if kmh is not None:
        return kmh / 3.6
    return None


def to_si(sentence: Any) -> dict[str, Any]:
    """Engineering values of a parsed sentence: {"type": formatter, "talker": ..., quantity: SI or None}."""
    kind = sentence.sentence_type
    d: Sequence[str] = sentence.data
    out: dict[str, Any] = {"type": kind, "talker": sentence.talker}
    if kind in ("HDT", "HDM"):
        out["heading"] = _rad(_f(d, 0))
    elif kind == "THS":
        out["heading"] = _rad(_f(d, 0))
        out["mode"] = _s(d, 1)
        out["valid"] = _s(d, 1) in ("A", "E", "M", "S")
    elif kind == "ROT":
        r = _f(d, 0)
        out["rot"] = None if r is None else r * DEG / 60.0
        out["valid"] = _s(d, 1) == "A"
    elif kind == "VHW":
        out["heading"] = _rad(_f(d, 0))
        out["stw"] = _speed_si(_f(d, 4), _f(d, 6))
    elif kind == "RSA":
        out["rudder"] = _rad(_f(d, 0))
        out["valid"] = _s(d, 1) == "A"
        out["rudder_port"] = _rad(_f(d, 2))
        out["valid_port"] = _s(d, 3) == "A"
    elif kind == "RMC":
        out["valid"] = _s(d, 1) == "A"
        out["lat"] = _latlon_si(_s(d, 2), _s(d, 3), "S")
        out["lon"] = _latlon_si(_s(d, 4), _s(d, 5), "W")
        out["sog"] = _speed_si(_f(d, 6), None)
        out["cog"] = _rad(_f(d, 7))
    elif kind == "VTG":
        out["cog"] = _rad(_f(d, 0))
        out["sog"] = _speed_si(_f(d, 4), _f(d, 6))
    elif kind == "GGA":
        out["lat"] = _latlon_si(_s(d, 1), _s(d, 2), "S")
        out["lon"] = _latlon_si(_s(d, 3), _s(d, 4), "W")
        q = _f(d, 5)
        out["quality"] = None if q is None else int(q)
        n = _f(d, 6)
        out["satellites"] = None if n is None else int(n)
        out["hdop"] = _f(d, 7)
        out["altitude"] = _f(d, 8)
    elif kind == "GSV":
        n = _f(d, 2)
        out["in_view"] = None if n is None else int(n)
    elif kind == "GSA":
        fx = _f(d, 1)
        out["fix"] = None if fx is None else int(fx)
        out["satellites"] = sum(1 for x in d[2:14] if x)
        out["pdop"], out["hdop"], out["vdop"] = _f(d, 14), _f(d, 15), _f(d, 16)
    elif kind == "HTC":
        out.update(_htc_si(d))
    elif kind == "HTD":
        out.update(_htc_si(d))
        out["rudder_exceeded"] = _s(d, 13) == "V"
        out["off_heading_exceeded"] = _s(d, 14) == "V"
        out["off_track_exceeded"] = _s(d, 15) == "V"
        out["vessel_heading"] = _rad(_f(d, 16))
    elif kind == "ALR":
        out.update(alarm_id=_s(d, 1), active=_s(d, 2) == "A", acknowledged=_s(d, 3) == "A", text=_s(d, 4))
    elif kind == "ALF":
        out.update(alert_id=_s(d, 8), instance=_s(d, 9), priority=_s(d, 5), state=_s(d, 6), text=_s(d, 12))
    elif kind == "ACN":
        out.update(alert_id=_s(d, 2), instance=_s(d, 3), command=_s(d, 4))
    elif kind == "HBT":
        out.update(interval=_f(d, 0), ok=_s(d, 1) == "A", seq=_s(d, 2))
    elif kind == "TXT":
        out["text"] = _s(d, 3)
    elif kind == "XTE":
        out["xte"] = _xte_si(_f(d, 2), _s(d, 3), _s(d, 4))
        out["mode"] = _s(d, 5)
        out["valid"] = _s(d, 0) == "A" and _s(d, 1) == "A" and _s(d, 5) != "N" and out["xte"] is not None
    elif kind == "APB":
        out["xte"] = _xte_si(_f(d, 2), _s(d, 3), _s(d, 4))
        out["mode"] = _s(d, 14)
        out["valid"] = _s(d, 0) == "A" and _s(d, 1) == "A" and _s(d, 14) != "N" and out["xte"] is not None
        out["arrived"] = _s(d, 5) == "A"
        out["perpendicular"] = _s(d, 6) == "A"
        out["bearing_origin_dest"], out["bearing_origin_dest_ref"] = _rad(_f(d, 7)), _s(d, 8)
        out["dest_id"] = _s(d, 9)
        out["bearing_to_dest"], out["bearing_to_dest_ref"] = _rad(_f(d, 10)), _s(d, 11)
        out["heading_to_steer"], out["heading_to_steer_ref"] = _rad(_f(d, 12)), _s(d, 13)
    elif kind == "RMB":
        out["xte"] = _xte_si(_f(d, 1), _s(d, 2), "N")
        out["mode"] = _s(d, 13)
        out["valid"] = _s(d, 0) == "A" and _s(d, 13) != "N" and out["xte"] is not None
        out["origin_id"], out["dest_id"] = _s(d, 3), _s(d, 4)
        out["dest_lat"] = _latlon_si(_s(d, 5), _s(d, 6), "S")
        out["dest_lon"] = _latlon_si(_s(d, 7), _s(d, 8), "W")
        rng = _f(d, 9)
        out["range"] = None if rng is None else rng * NM
        out["bearing_to_dest"] = _rad(_f(d, 10))
        out["closing_velocity"] = _speed_si(_f(d, 11), None)
        out["arrived"] = _s(d, 12) == "A"
    elif kind == "RTE":
        tot, num = _f(d, 0), _f(d, 1)
        out["total"] = None if tot is None else int(tot)
        out["number"] = None if num is None else int(num)
        out["working"] = _s(d, 2) == "w"
        out["route_id"] = _s(d, 3)
        out["waypoints"] = [w for w in d[4:] if w]
    elif kind == "WPL":
        out["lat"] = _latlon_si(_s(d, 0), _s(d, 1), "S")
        out["lon"] = _latlon_si(_s(d, 2), _s(d, 3), "W")
        out["wp_id"] = _s(d, 4)
    else:
        out["fields"] = list(d)
    return out


# --- the receiver's gate -----------------------------------------------------------------------------------


class SentenceGate:
    """Parses incoming lines, passes the good ones, counts and logs (rate-limited) the bad ones.

    `sentences`: formatters to accept (default: the project's, `PROJECT_SENTENCES`); `talkers`: accepted
    talker ids (None: any). Logging: the first drop of each reason at once, then at most one line per
    `log_interval` seconds per reason with the number dropped meanwhile. `clock` is injected.
    """

    def __init__(
        self,
        *,
        sentences: Iterable[str] | None = PROJECT_SENTENCES,
        talkers: Iterable[str] | None = KNOWN_TALKERS,
        require_checksum: bool = True,
        log_interval: float = 10.0,
        logger: logging.Logger | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.sentences = None if sentences is None else frozenset(s.upper() for s in sentences)
        self.talkers = None if talkers is None else frozenset(t.upper() for t in talkers)
        self.require_checksum = require_checksum
        self.log_interval = log_interval
        self.log = logger or log
        self.clock = clock
        self.counters: dict[str, int] = {"accepted": 0, **{r: 0 for r in REASONS}}
        self._last_log: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    @property
    def dropped(self) -> int:
        return sum(v for k, v in self.counters.items() if k != "accepted")

    def feed(self, line: str | bytes) -> Any | None:
        try:
            s = parse_line(
                line, require_checksum=self.require_checksum, talkers=self.talkers, sentences=self.sentences
            )
        except NmeaError as exc:
            self._drop(exc.reason, str(exc))
            return None
        except (UnicodeDecodeError, ValueError) as exc:  # anything pynmea2 itself refuses
            self._drop("malformed", str(exc))
            return None
        self.counters["accepted"] += 1
        return s

    def _drop(self, reason: str, message: str) -> None:
        self.counters[reason] = self.counters.get(reason, 0) + 1
        now = self.clock()
        last = self._last_log.get(reason)
        if last is None or now - last >= self.log_interval:
            n = self._suppressed.pop(reason, 0)
            more = f" ({n} more since the last report)" if n else ""
            self.log.warning("NMEA 0183 sentence dropped: %s%s", message, more)
            self._last_log[reason] = now
        else:
            self._suppressed[reason] = self._suppressed.get(reason, 0) + 1
