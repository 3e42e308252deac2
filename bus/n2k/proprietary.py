"""The project's two proprietary NMEA 2000 frames (Proprietary B, single frame, PDU2): their encoders and
decoders, through the raw codec, for the autopilot's HAL and the bridge panel. Their layouts are `PgnDef`
rows in `bus.n2k.pgns.PROPRIETARY` (the owner), described again in `firmware/hal/steering_stand.dbc` for
cantools (a test checks they agree).

127237 has no field for the active controller of the speed-scheduled bank, the alarm set or the filtered
setpoint, which a steering stand must see on the bus. So the autopilot sends, in the same 250 ms status
cycle as 127237, a proprietary status extension; and the bridge panel acknowledges alarms with a
proprietary command (NMEA 2000 has no acknowledge in 127237).

Both start with the Proprietary B header: manufacturer code (11 bits; `PLACEHOLDER_MANUFACTURER` 2000,
an unassigned code), 2 reserved bits (ones), industry group (3 bits, 4 = marine). A receiver ignores frames
with another manufacturer code.

65300 Autopilot status extension (autopilot -> all), priority 3, with every 127237:

| bits | field | unit |
|---|---|---|
| 0-10 | manufacturerCode | 2000 |
| 11-12 | reserved | ones |
| 13-15 | industryCode | 4 |
| 16-19 | mode | the autopilot core's mode code (firmware/core/io.py) |
| 20-23 | controller | active controller index of the bank, 0-based |
| 24-31 | alarms | active alarm bits: the condition alone (core `alarms`; names in `pgns.BITLOOKUPS`) |
| 32-39 | alarmsUnacked | unacknowledged alarm bits (active or rectified; core `alarms_unacked`) |
| 40-55 | setpoint | uint16, 0.0001 rad (reference-model heading) |
| 56-63 | switches | controller switch counter, mod 256 |

65301 Autopilot command (panel -> autopilot), priority 3: header as above; bits 16-23 command (1 =
acknowledge alarms, 2 = change heading by arg, 3 = start the sea trial, arg = its PRBS rudder amplitude, 0 =
the default 1 deg); bits 24-39 arg (int16, 0.0001 rad); bits 40-63 ones.

65302 Autopilot alarms in 16 bits (autopilot -> all), priority 3: 65300's alarm bytes hold bits 0-7; NAV
mode's alarms are bits 8-13 (course difference, end of track, position lost, low speed, the early
course-change warning, wheel-over). While any bit of 8-15 is set in either set, the autopilot sends a 65302
just before each 65300 of the status cycle; with none set it sends none (a heading-mode bus carries what it
always did, and a reader of 65300 alone reads bits 0-7 as before):

| bits | field | unit |
|---|---|---|
| 0-15 | header | as above |
| 16-31 | alarms | the active alarm bits 0-15 (core `alarms`) |
| 32-47 | alarmsUnacked | the unacknowledged alarm bits 0-15 (core `alarms_unacked`) |
| 48-63 | reserved | ones |

A reader merges them with `WideAlarms`: a 65300 takes bits 8-15 from the 65302 received since the previous
65300, none: zero.
"""

from __future__ import annotations

from typing import TypedDict

from bus.n2k import pgns
from bus.n2k.claim import PLACEHOLDER_MANUFACTURER

STATUS_PGN = pgns.STATUS_EXT_PGN
COMMAND_PGN = pgns.COMMAND_PGN
PRIORITY = pgns.PROPRIETARY[STATUS_PGN].priority
MANUFACTURER = PLACEHOLDER_MANUFACTURER
INDUSTRY = pgns.INDUSTRY_MARINE
HEADER = pgns.PROPRIETARY_HEADER

ALARMS_PGN = pgns.ALARMS_PGN
CMD_ACK = pgns.CMD_ACK
CMD_CHANGE_HEADING = pgns.CMD_CHANGE_HEADING
CMD_TRIAL = pgns.CMD_TRIAL

_STATUS = pgns.PROPRIETARY[STATUS_PGN]
_COMMAND = pgns.PROPRIETARY[COMMAND_PGN]
_ALARMS = pgns.PROPRIETARY[ALARMS_PGN]
LOW_BITS = 0xFF  #: the alarm bits 65300 carries; 65302 carries the rest


def encode_status(mode: int, controller: int, alarms: int, unacked: int, setpoint: int,
                  switches: int) -> bytes:
    """65300 from the core's outputs; each value is cut to its field's width (the switch counter mod 256)."""
    return _STATUS.encode({
        "manufacturerCode": MANUFACTURER,
        "industryCode": INDUSTRY,
        "mode": mode & 0xF,
        "controller": controller & 0xF,
        "alarms": alarms & 0xFF,
        "alarmsUnacked": unacked & 0xFF,
        "setpoint": setpoint & 0xFFFF,
        "switches": switches & 0xFF,
    })


class StatusFields(TypedDict):
    """The fields of a 65300 status extension (raw wire integers; names as in the `PROPRIETARY` row)."""

    mode: int
    controller: int
    alarms: int
    alarmsUnacked: int
    setpoint: int
    switches: int


def decode_status(payload: bytes) -> StatusFields | None:
    """The fields of a 65300 (without its header), or None if it is short or another manufacturer's."""
    if len(payload) < 8 or not pgns.proprietary_header_ok(payload):
        return None
    r = _STATUS.decode(payload)
    return {
        "mode": r["mode"],
        "controller": r["controller"],
        "alarms": r["alarms"],
        "alarmsUnacked": r["alarmsUnacked"],
        "setpoint": r["setpoint"],
        "switches": r["switches"],
    }


def encode_command(cmd: int, arg: int = 0) -> bytes:
    if not 0 <= cmd <= 255:
        raise ValueError(f"command {cmd} outside 0..255")
    if not -32768 <= arg <= 32767:
        raise ValueError(f"argument {arg} outside int16")
    return _COMMAND.encode(
        {"manufacturerCode": MANUFACTURER, "industryCode": INDUSTRY, "command": cmd, "arg": arg}
    )


def alarms_wide(alarms: int, unacked: int) -> bool:
    """True when 65300 alone cannot say the alarms (a bit above 7 set in either set): then a 65302 is sent
    just before it."""
    return ((alarms | unacked) & ~LOW_BITS & 0xFFFF) != 0


def encode_alarms(alarms: int, unacked: int) -> bytes:
    """65302 from the core's outputs: both alarm sets, 16 bits each."""
    return _ALARMS.encode({"manufacturerCode": MANUFACTURER, "industryCode": INDUSTRY,
                           "alarms": alarms & 0xFFFF, "alarmsUnacked": unacked & 0xFFFF})


class AlarmFields(TypedDict):
    """The fields of a 65302 (16-bit alarm sets)."""

    alarms: int
    alarmsUnacked: int


def decode_alarms(payload: bytes) -> AlarmFields | None:
    """The two alarm sets of a 65302, or None if it is short or another manufacturer's."""
    if len(payload) < 8 or not pgns.proprietary_header_ok(payload):
        return None
    r = _ALARMS.decode(payload)
    return {"alarms": r["alarms"], "alarmsUnacked": r["alarmsUnacked"]}


class WideAlarms:
    """A reader's merge of 65302 into 65300: `alarms(payload)` on each 65302, `status(fields)` on each
    decoded 65300 returns it with bits 8-15 of both sets from the 65302 received since the previous 65300
    (none received: zero)."""

    def __init__(self) -> None:
        self.high = (0, 0)  # bits 8-15 of alarms, alarmsUnacked from the last 65302 not yet used
        self._fresh = False

    def alarms(self, payload: bytes) -> AlarmFields | None:
        d = decode_alarms(payload)
        if d is not None:
            self.high = (d["alarms"] & ~LOW_BITS, d["alarmsUnacked"] & ~LOW_BITS)
            self._fresh = True
        return d

    def status(self, d: StatusFields) -> StatusFields:
        hi_a, hi_u = self.high if self._fresh else (0, 0)
        self._fresh = False
        if not hi_a and not hi_u:
            return d
        return {**d, "alarms": d["alarms"] | hi_a, "alarmsUnacked": d["alarmsUnacked"] | hi_u}


def decode_command(payload: bytes) -> tuple[int, int] | None:
    """(command, arg) of a 65301 (5 bytes at least: a shorter tail reads as ones), or None."""
    if len(payload) < 5 or not pgns.proprietary_header_ok(payload):
        return None
    r = _COMMAND.decode(bytes(payload[:8]).ljust(8, b"\xff"))
    return r["command"], r["arg"]
