"""Output drivers: the core's `Outputs` -> NMEA 2000 frames and NMEA 0183 sentences.

NMEA 2000 (through the autopilot's `N2kNode`):

* 127245 Rudder, every tick while the core gives a valid order: instance 0, Direction Order (1 = to
  starboard, 2 = to port, 0 = midships) and Angle Order (0.0001 rad); Position not available (the gear
  reports it). In STANDBY no order is sent; in lockstep the autopilot still answers each tick with a 127245
  carrying Direction Order "No Order" and Angle Order "not available" (no order, see docs/nodes.md).
* 127237 Heading/Track control every 250 ms (status): steering mode (0 main steering in STANDBY,
  3 heading control stand-alone in AUTO/TURN, 2 follow-up in OVERRIDE), turn mode (turn-rate controlled),
  override, commanded rudder angle and direction, heading to steer, rudder limit and whether it is
  exceeded, off-heading limit and whether it is exceeded, rate-of-turn order (the preset rate), vessel
  heading.
* 65300 proprietary status extension with every 127237 (active controller, alarms, setpoint, switch
  counter; `bus.n2k.proprietary`, described in `steering_stand.dbc`); just before it, while an alarm bit
  above 7 (NAV's) is set, 65302 with both alarm sets in 16 bits.

NMEA 0183 (talker AG, autopilot general): HTD once a second; ALR for each alarm when its state changes
(condition or acknowledgement); TXT for boot and notices.
"""

from __future__ import annotations

from typing import Any

from bus.n2k import proprietary
from bus.n2k.pgns import PGNS
from firmware.hal import wire

PGN_RUDDER = 127245
PGN_HTC = 127237

_RUDDER = PGNS[PGN_RUDDER]
_HTC = PGNS[PGN_HTC]

# core mode -> 127237 steering mode / HTD selected steering mode
STEERING_MODE = {0: 0, 1: 3, 2: 3, 3: 2, 4: 3, 5: 5}  # TRIAL (4): the autopilot steers; NAV (5): track
HTD_MODE = {0: "M", 1: "S", 2: "S", 3: "R", 4: "S", 5: "T"}

ALARM_TEXT = {
    0: "OFF HEADING",
    1: "HEADING LOST",
    2: "SPEED LOG LOST",
    3: "STEERING FAILURE",
    4: "TASK OVERRUN",
    5: "SETTINGS CORRUPT",
    6: "HEADING FROZEN",
    7: "XTE LIMIT",
    8: "COURSE DIFFERENCE",
    9: "END OF TRACK",
    10: "POSITION LOST",
    11: "LOW SPEED",
    12: "COURSE CHANGE AHEAD",
    13: "WHEEL OVER",
}


def direction(order: int) -> int:
    return 1 if order > 0 else (2 if order < 0 else 0)


def rudder_order_payload(order: int) -> bytes:
    return _RUDDER.encode({"instance": 0, "directionOrder": direction(order), "angleOrder": order})


NO_ORDER_PAYLOAD = _RUDDER.encode({"instance": 0, "directionOrder": 0})


def htc_status_payload(out: Any, heading: int | None, heading_valid: bool) -> bytes:
    mode = out.mode
    auto = mode in (1, 2, 5)
    valid = out.rudder_order_valid
    f = {
        "rudderLimitExceeded": 1 if out.rudder_limit_exceeded else 0,
        "offHeadingLimitExceeded": 1 if out.off_heading_exceeded else 0,
        "override": 1 if mode == 3 else 0,
        "steeringMode": STEERING_MODE.get(mode, 7),
        "turnMode": (2 if out.turn_mode == 1 else 1) if auto else 7,  # radius / turn rate controlled
        "headingReference": 0,
        "commandedRudderDirection": direction(out.rudder_order) if valid else 7,
        "commandedRudderAngle": out.rudder_order if valid else wire.S16_NA,
        "headingToSteerCourse": out.heading_to_steer if auto else wire.U16_NA,
        "rudderLimit": max(0, out.rudder_limit),
        "offHeadingLimit": max(0, out.off_heading_limit),
        "radiusOfTurnOrder": min(32764, max(0, out.radius)),
        "rateOfTurnOrder": min(32764, (out.rot_preset + 500) // 1000),
        "vesselHeading": heading if (heading_valid and heading is not None) else wire.U16_NA,
    }
    return _HTC.encode(f)


def alarms_payload(out: Any) -> bytes | None:
    """65302 (both alarm sets in 16 bits) when 65300's 8 bits cannot say them (`proprietary.alarms_wide`),
    else None: sent just before the 65300."""
    if not proprietary.alarms_wide(out.alarms, out.alarms_unacked):
        return None
    return proprietary.encode_alarms(out.alarms, out.alarms_unacked)


def status_ext_payload(out: Any) -> bytes:
    return proprietary.encode_status(out.mode, out.controller, out.alarms, out.alarms_unacked, out.setpoint,
                                    out.switches)


# ---- NMEA 0183 -----------------------------------------------------------------------------------------
def sentence(address: str, fields: list[str]) -> str:
    """`$<address>,<fields>*hh` (no CR LF); text fields are the caller's business; at most 80 characters."""
    body = address + "," + ",".join(fields)
    s = f"${body}*{wire.checksum(body.encode('ascii', 'replace')):02X}"
    if len(s) > 80:
        raise ValueError(f"sentence longer than 82 characters with CR LF: {s!r}")
    return s


def _deg(raw: int, nd: int = 1) -> str:
    return f"{raw * wire.HEADING_RES / wire.DEG:.{nd}f}"


def htd_sentence(out: Any, heading: int | None, heading_valid: bool, talker: str = "AG") -> str:
    mode = out.mode
    auto = mode in (1, 2, 5)
    valid = out.rudder_order_valid
    order = out.rudder_order
    fields = [
        "A" if mode == 3 else "V",
        _deg(abs(order)) if valid else "",
        ("R" if order >= 0 else "L") if valid else "",
        HTD_MODE.get(mode, "M"),
        ("R" if out.turn_mode == 1 else "T") if auto else "N",
        _deg(out.rudder_limit),
        _deg(out.off_heading_limit),
        f"{out.radius / wire.NM:.3f}",
        f"{out.rot_preset * wire.ROT_RES / wire.DEG * 60.0:.1f}",
        _deg(out.heading_to_steer) if auto else "",
        "",
        "",
        "T",
        "V" if out.rudder_limit_exceeded else "A",
        "V" if out.off_heading_exceeded else "A",
        "",
        _deg(heading) if (heading_valid and heading is not None) else "",
    ]
    return sentence(talker + "HTD", fields)


def hhmmss(t: float) -> str:
    s = t % 86400.0
    h = int(s // 3600)
    m = int(s % 3600 // 60)
    return f"{h:02d}{m:02d}{s % 60:05.2f}"


def alr_sentence(t: float, bit: int, active: bool, acked: bool, talker: str = "AG") -> str:
    text = ALARM_TEXT.get(bit, f"ALARM {bit}")
    return sentence(talker + "ALR", [hhmmss(t), f"{bit + 1:03d}", "A" if active else "V",
                                      "A" if acked else "V", text])


def txt_sentences(text: str, ident: int = 1, talker: str = "AG") -> list[str]:
    text = "".join(ch if 32 <= ord(ch) < 127 and ch not in "$!*,\\^~" else " " for ch in text)
    chunks = [text[i : i + 60] for i in range(0, len(text), 60)] or [""]
    chunks = chunks[:99]
    n = len(chunks)
    return [sentence(talker + "TXT", [f"{n:02d}", f"{i + 1:02d}", f"{ident:02d}", c])
            for i, c in enumerate(chunks)]


class AlarmTracker:
    """Turns the core's alarm bits into ALR sentences when an alarm's condition or acknowledgement changes."""

    def __init__(self) -> None:
        self.active = 0
        self.unacked = 0

    def changes(self, t: float, alarms: int, unacked: int) -> list[str]:
        if alarms == self.active and unacked == self.unacked:
            return []
        out = []
        changed = (alarms ^ self.active) | (unacked ^ self.unacked)
        bit = 0
        while changed >> bit:
            if (changed >> bit) & 1:
                out.append(alr_sentence(t, bit, bool((alarms >> bit) & 1), not ((unacked >> bit) & 1)))
            bit += 1
        self.active = alarms
        self.unacked = unacked
        return out
