"""The bridge panel: an NMEA 2000 node (NAME class 40, function 140 "mode controller") that commands the
autopilot and shows its status, exactly as `stand console` does.

Commands go over the bus, never into the firmware's memory:

* engage / standby / heading to steer / rudder limit / off-heading limit: 127237 Heading/Track control
  with only the fields that change (the others "not available", which the autopilot reads as "no change");
  a heading to steer with a named direction (`set_heading(rad, "port")`) carries 127237's Commanded Rudder
  Direction (HTC: L / R); turns by radius (`set_radius(m)`) and at a rate of turn (`set_rate_of_turn`)
  carry the Turn Mode with the Radius / Rate of Turn Order (HTC: turn mode R / T with the radius / rate);
* acknowledge, change-heading-by and the sea trial: the proprietary 65301 command (`bus/n2k/proprietary.py`,
  DBC in `firmware/hal/steering_stand.dbc`); NMEA 2000 has no acknowledge in 127237;
* with an NMEA 0183 port (`via="n0183"`), the same as HTC and ACN sentences (talker II).

`service()` reads the bus and decodes the autopilot's 127237 and 65300 status into `status` (SI units) and
its 127245 orders into `rudder_order`; only frames from the address the autopilot's NAME has claimed count.

A command is followed up until the autopilot's status shows it, as a bridge panel does on a bus that can lose
frames (a 127237 command is a three-frame fast packet: one lost frame loses it). `follow_up()`, called once
per control period by its host (the stand at each tick, `ship-plant run` before each tick, the console at
each refresh), sends again a command that the status has not confirmed `confirm_s` (1 s: four of the
autopilot's status periods) after it was sent, at most `resends` (4) times, then gives it up and says so in
`notes`; it sends at most one command per period, none in a period in which the operator pressed a button
(the core takes one command per tick). In lockstep (`tick_s`) the window is at least two ticks: the status
of a tick leaves after its answer, so only the next tick's answer vouches that it is in (the host catches the
panel's view up with the autopilot's answers after each tick: `plant_emulator.session.PlantSession.catch_up`).
The time is the panel's clock: in a stand, the simulated time of the
ticks, so that a lockstep run stays deterministic. What confirms what:

* engage / standby / sea trial: the mode of the 65300 status extension (the 127237 steering mode before
  the first 65300): AUTO or TURN / STANDBY / TRIAL;
* heading to steer: the 127237 heading to steer equals the commanded one (wire units); a change-heading-by
  (65301) is confirmed by the heading to steer it leads to, and sent again as that heading to steer
  (absolute: a change sent twice would turn twice). The autopilot takes headings in AUTO and TURN only: a
  heading not confirmed while the status shows STANDBY (and no engage is under way) is given up at once;
* rudder limit, off-heading limit: the 127237 limit equals the commanded one, or has changed since the
  command (the autopilot clamps it to its range);
* acknowledge: the 65300 unacknowledged bits that were set when it was sent are cleared (with none set,
  there is nothing to confirm);
* radius / rate of turn: the 127237 radius / rate of turn order equals the commanded one, with the turn
  mode it selects (or n/a: the status shows no turn mode in STANDBY).

Counters (`counters()`): `commands` (operator commands), `resent`, `confirmed_after_resend`, `unconfirmed`
(given up), `pending`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, TypedDict

import can

from bus import nmea0183
from bus.n2k import proprietary
from bus.n2k.claim import Name, make_name
from bus.n2k.node import N2kNode, ProductInfo
from bus.n2k.pgns import PGNS, S16_NA, U16_NA

PANEL_NAME = make_name("panel", 0x0C0001)
PANEL_ADDRESS = 30
_HTC = PGNS[127237]
_RES = _HTC.field("headingToSteerCourse").resolution  # 0.0001 rad: every angle of 127237, 127245, 65300/1
_ROT_ORDER_RES = _HTC.field("rateOfTurnOrder").resolution  # 3.125e-5 rad/s
ROT_ORDER_MAX = 32000  # 1 rad/s: the largest rate of turn order the autopilot takes
RADIUS_MIN_M, RADIUS_MAX_M = 50, 30000  # the radius of turn the autopilot takes (firmware.core.io RADIUS_*)
XTE_LIMIT_MIN_M, XTE_LIMIT_MAX_M = 10, 10000  # NAV's cross-track error limit (firmware.core.io XTE_LIMIT_*)
LOOKAHEAD_MIN_M, LOOKAHEAD_MAX_M = 10, 10000  # NAV's lookahead, 0 = automatic (io.LOOKAHEAD_MAX)
_DIR_N2K = {"starboard": 1, "port": 2}  # 127237 Commanded Rudder Direction (DIRECTION_RUDDER)
_DIR_0183 = {"starboard": "R", "port": "L"}  # HTC commanded rudder direction
_PER_RAD = round(1.0 / _RES)  # 10000 (an exact integer)
_FULL = 62832  # wire units per turn (the firmware core's HEADING_FULL)
_HALF = 31416
CONFIRM_S = 1.0  # a command not shown by the status after this long (panel clock) is sent again
RESENDS = 4  # at most this many times; then it is given up (`notes`, `unconfirmed`)
_ENGAGED = (1, 2, 5)  # 65300 modes AUTO, TURN, NAV
_TRIAL = 4  # 65300 mode TRIAL (the sea trial, firmware/core/trial.py)
_TRIAL_AMP_DEFAULT = 175  # the trial's default amplitude, 0.0001 rad (firmware/core/trial.py TRIAL_AMP)
_NAV = 5  # 65300 mode NAV (track control, issue 19: firmware.core.io MODE_NAV)
_STEERING_TO_MODE = {0: 0, 3: 1, 4: 1, 2: 3}  # 127237 steering mode -> core mode (before the first 65300)


class PanelStatus(TypedDict, total=False):
    """`BridgePanel.status`: the autopilot's last 127237 in SI units (None = not available); empty before."""

    steering_mode: int
    heading_to_steer: float | None
    commanded_rudder: float | None
    rudder_limit: float | None
    rudder_limit_exceeded: bool
    off_heading_limit: float | None
    off_heading_exceeded: bool
    vessel_heading: float | None


class PanelExt(TypedDict, total=False):
    """`BridgePanel.ext`: the autopilot's last 65300 (`proprietary.StatusFields`, raw) and its setpoint in
    rad; empty before the first."""

    mode: int
    controller: int
    alarms: int
    alarmsUnacked: int
    setpoint: int
    switches: int
    setpoint_rad: float


@dataclasses.dataclass
class _Pending:
    """A command sent and not yet shown by the autopilot's status."""

    what: str  # for the notes: "heading 120.0 deg"
    send: Callable[[], bool]  # sends it (again)
    confirmed: Callable[[], bool]
    since: float  # panel clock of the last send
    target: int | None = None  # heading commands: the heading to steer they lead to (wire units)
    sends: int = 1


def _wire(rad: float) -> int:
    if not math.isfinite(rad):
        raise ValueError(f"angle must be finite, got {rad!r}")
    return int(round(rad * _PER_RAD))


class BridgePanel:
    def __init__(self, can_bus: can.BusABC, clock: Callable[[], float], autopilot_name: Name | int, *,
                 port: Any = None, via: str = "n2k", name: Any = PANEL_NAME,
                 address: int = PANEL_ADDRESS, confirm_s: float = CONFIRM_S,
                 resends: int = RESENDS, tick_s: float | None = None) -> None:
        if via not in ("n2k", "n0183"):
            raise ValueError("via must be n2k or n0183")
        if via == "n0183" and port is None:
            raise ValueError("an NMEA 0183 panel needs a port")
        self.node = N2kNode(can_bus, name, address, clock=clock,
                            product_info=ProductInfo(model_id="steering-stand bridge panel",
                                                     product_code=140))
        self.clock = clock
        self.autopilot_name = autopilot_name
        self.port = port
        self.via = via
        self.status: PanelStatus = {}
        self.ext: PanelExt = {}
        self._wide = proprietary.WideAlarms()  # 65302: NAV's alarm bits 8-13 into `ext`
        self.rudder_order: float | None = None
        self.status_frames = 0
        self.ext_frames = 0
        self.sent = 0
        self.lines_in = 0
        self.history: list[dict[str, Any]] = []  # (t, controller, mode) at each change, from 65300
        self.keep_history = True
        self.status_raw: dict[str, int] = {}  # the last 127237 from the autopilot, wire units
        # in lockstep (`tick_s`: the tick) a tick's status leaves after its answer, so the status that shows
        # a command sent before tick k is certain to be in only once the answer of tick k+1 is: two ticks
        self.confirm_s = confirm_s if tick_s is None else max(confirm_s, 2.0 * tick_s)
        self.resends = resends  # 0: no follow-up
        self.resent = 0
        self.confirmed_after_resend = 0
        self.unconfirmed = 0
        self.notes: list[str] = []  # what the follow-up did (re-sent, given up), for the host to show
        self._pending: dict[str, _Pending] = {}  # by what it sets: mode, heading, rudder_limit, ...
        self._pressed = False  # a command was sent since the last follow_up

    @property
    def name(self) -> Any:
        return self.node.name

    def start(self) -> None:
        self.node.start()

    # ---- commands ----------------------------------------------------------------------------------------
    def _htc(self, **fields: int) -> bool:
        return self.node.send_payload(127237, _HTC.encode(fields))

    def _htc_0183(self, mode: str | None = None, *, heading_to_steer: float | None = None,
                  rudder_limit: float | None = None, off_heading_limit: float | None = None,
                  turn_mode: str | None = None, radius: float | None = None, rate: float | None = None,
                  direction: str | None = None) -> bool:
        """An HTC with the steering mode and the SI values given (`bus.nmea0183.htc`), the others empty."""
        self.port.write_line(nmea0183.htc(mode=mode, turn_mode=turn_mode, heading_to_steer=heading_to_steer,
                                          rudder_limit=rudder_limit, off_heading_limit=off_heading_limit,
                                          radius=radius, rate=rate, direction=direction))
        return True

    def _press(self, send: Callable[[], bool]) -> bool:
        """An operator command: sent once now (the follow-up may send it again)."""
        self.sent += 1
        self._pressed = True
        return send()

    def _track(self, slot: str, what: str, send: Callable[[], bool], confirmed: Callable[[], bool],
               target: int | None = None) -> None:
        """Follow the command up (module doc); a newer command for the same setting replaces it."""
        self._pending.pop(slot, None)
        if self.resends > 0:
            self._pending[slot] = _Pending(what, send, confirmed, self.clock(), target)

    def _send_mode(self, engage: bool) -> bool:
        if self.via == "n0183":
            return self._htc_0183(mode="S" if engage else "M")
        return self._htc(steeringMode=3 if engage else 0)

    def _send_heading(self, raw: int, direction: str | None = None) -> bool:
        """The heading to steer; `direction` "port" / "starboard" names the way to turn (127237's commanded
        rudder direction 2 / 1, HTC's L / R), None the short way (the field left n/a / empty)."""
        if self.via == "n0183":
            return self._htc_0183(heading_to_steer=raw * _RES, direction=_DIR_0183.get(direction or ""))
        if direction is None:
            return self._htc(headingToSteerCourse=raw)
        return self._htc(headingToSteerCourse=raw, commandedRudderDirection=_DIR_N2K[direction])

    def engage(self) -> bool:
        def send() -> bool:
            return self._send_mode(True)

        ok = self._press(send)
        self._track("mode", "engage", send, lambda: self._mode() in _ENGAGED)
        return ok

    def track(self) -> bool:
        """Track control (NAV): the autopilot steers the chart plotter's track. 127237 Steering Mode 5
        "Track Control" (HTC steering mode T); confirmed by the 65300 mode NAV (`_NAV`)."""
        def send() -> bool:
            if self.via == "n0183":
                return self._htc_0183(mode="T")
            return self._htc(steeringMode=5)

        ok = self._press(send)
        self._track("mode", "track control", send, lambda: self._mode() == _NAV)
        return ok

    def standby(self) -> bool:
        def send() -> bool:
            return self._send_mode(False)

        ok = self._press(send)
        self._track("mode", "standby", send, lambda: self._mode() == 0)
        return ok

    def set_heading(self, rad: float, direction: str | None = None) -> bool:
        """A preset heading; `direction` None (the short way), "port" or "starboard" (that way round)."""
        if direction is not None and direction not in _DIR_N2K:
            raise ValueError(f"direction {direction!r} not port or starboard")
        raw = _wire(rad % (2 * math.pi)) % _FULL
        ok = self._press(lambda: self._send_heading(raw, direction))
        way = "" if direction is None else f" to {direction}"
        self._track_heading(raw, f"heading {raw * _RES * 180 / math.pi:.1f} deg{way}", direction)
        return ok

    def _track_heading(self, raw: int, what: str, direction: str | None = None) -> None:
        self._track("heading", what, lambda: self._send_heading(raw, direction),
                    lambda: self._hts_raw() == raw, raw)

    def set_radius(self, m: float) -> bool:
        """Turns by radius: the preset radius of turn (m) and the turn mode "radius controlled" (127237 Turn
        Mode 2 and Radius of Turn Order; HTC turn mode R and the radius in NM)."""
        if not RADIUS_MIN_M <= m <= RADIUS_MAX_M:
            raise ValueError(f"radius {m!r} m outside [{RADIUS_MIN_M}, {RADIUS_MAX_M}]")
        raw = int(round(m))

        def send() -> bool:
            if self.via == "n0183":
                return self._htc_0183(turn_mode="R", radius=float(raw))
            return self._htc(turnMode=2, radiusOfTurnOrder=raw)

        ok = self._press(send)
        self._track("turn", f"radius {raw} m", send,
                    lambda: self.status_raw.get("radiusOfTurnOrder") == raw
                    and self.status_raw.get("turnMode") in (2, 7))
        return ok

    def set_rate_of_turn(self, rad_s: float) -> bool:
        """Turns at a preset rate of turn (rad/s, magnitude) and the turn mode "turn rate controlled" (127237
        Turn Mode 1 and Rate of Turn Order, 3.125e-5 rad/s; HTC turn mode T and the rate in deg/min)."""
        raw = int(round(abs(rad_s) / _ROT_ORDER_RES))
        if not 0 < raw <= ROT_ORDER_MAX:
            raise ValueError(f"rate of turn {rad_s!r} rad/s outside (0, 1] rad/s")

        def send() -> bool:
            if self.via == "n0183":
                return self._htc_0183(turn_mode="T", rate=raw * _ROT_ORDER_RES)
            return self._htc(turnMode=1, rateOfTurnOrder=raw)

        ok = self._press(send)
        self._track("turn", f"rate of turn {math.degrees(raw * _ROT_ORDER_RES):.2f} deg/s", send,
                    lambda: self.status_raw.get("rateOfTurnOrder") == raw
                    and self.status_raw.get("turnMode") in (1, 7))
        return ok

    def set_rudder_limit(self, rad: float) -> bool:
        if not 0 < rad <= math.radians(45):
            raise ValueError(f"rudder limit {rad!r} rad outside (0, 45 deg]")
        raw = _wire(rad)

        def send() -> bool:
            if self.via == "n0183":
                return self._htc_0183(rudder_limit=rad)
            return self._htc(rudderLimit=raw)

        ok = self._press(send)
        self._track("rudder_limit", f"rudder limit {math.degrees(rad):g} deg", send,
                    self._limit_shown("rudderLimit", raw))
        return ok

    def set_off_heading_limit(self, rad: float) -> bool:
        if not 0 < rad <= math.pi:
            raise ValueError(f"off-heading limit {rad!r} rad outside (0, 180 deg]")
        raw = _wire(rad)

        def send() -> bool:
            if self.via == "n0183":
                return self._htc_0183(off_heading_limit=rad)
            return self._htc(offHeadingLimit=raw)

        ok = self._press(send)
        self._track("off_heading_limit", f"off-heading limit {math.degrees(rad):g} deg", send,
                    self._limit_shown("offHeadingLimit", raw))
        return ok

    def change_heading(self, rad: float) -> bool:
        delta = _wire(rad)
        pending = self._pending.get("heading")
        base = pending.target if pending is not None else self._hts_raw()
        ok = self._press(lambda: self.node.send_payload(
            proprietary.COMMAND_PGN, proprietary.encode_command(proprietary.CMD_CHANGE_HEADING, delta),
            prio=proprietary.PRIORITY))
        if base is None:  # STANDBY: the autopilot takes no heading change; nothing to confirm
            self._pending.pop("heading", None)
        else:  # confirmed by, and sent again as, the heading to steer it leads to
            target = (base + max(1 - _HALF, min(_HALF - 1, delta))) % _FULL
            self._track_heading(target, f"change heading {math.degrees(rad):+.1f} deg "
                                        f"(heading {target * _RES * 180 / math.pi:.1f} deg)")
        return ok

    def trial(self, amplitude: float = 0.0, levels: int = 1) -> bool:
        """Start the sea trial (65301 command 3, `proprietary.CMD_TRIAL`): the autopilot, in AUTO, applies
        its trial pattern and hands back to STANDBY by itself; `amplitude` the PRBS rudder amplitude in rad
        (0: the autopilot's default, 1 deg); `levels` 2: the two-level PRBS (the amplitude and three times it;
        the command's argument negative). Confirmed by the 65300 mode TRIAL."""
        if not 0.0 <= amplitude <= math.radians(5.0):
            raise ValueError(f"trial amplitude {amplitude!r} rad outside [0, 5 deg]")
        if levels not in (1, 2):
            raise ValueError(f"trial levels {levels!r}: 1 or 2")
        raw = _wire(amplitude)
        if levels == 2:
            raw = -(raw or _TRIAL_AMP_DEFAULT)

        def send() -> bool:
            return self.node.send_payload(proprietary.COMMAND_PGN,
                                          proprietary.encode_command(proprietary.CMD_TRIAL, raw),
                                          prio=proprietary.PRIORITY)

        ok = self._press(send)
        self._track("mode", "sea trial", send, lambda: self._mode() == _TRIAL)
        return ok

    def _nav_setting(self, cmd: int, raw: int) -> bool:
        """One of NAV's settings (65301 commands 4 / 5; NMEA 0183 wiring: the proprietary $PSSTN): sent once,
        not followed up (no status field shows them: the autopilot's settings file and `Outputs.xte_limit` /
        `lookahead` do)."""
        def send() -> bool:
            if self.via == "n0183":
                xte = raw if cmd == proprietary.CMD_SET_XTE_LIMIT else None
                la = raw if cmd == proprietary.CMD_SET_LOOKAHEAD else None
                self.port.write_line(nmea0183.nav_settings(xte, la))
                return True
            return self.node.send_payload(proprietary.COMMAND_PGN, proprietary.encode_command(cmd, raw),
                                          prio=proprietary.PRIORITY)

        return self._press(send)

    def set_xte_limit(self, m: float) -> bool:
        """NAV's cross-track error limit (m, 10..10000): the alarm beyond it (65301 command 4)."""
        if not XTE_LIMIT_MIN_M <= m <= XTE_LIMIT_MAX_M:  # NaN too
            raise ValueError(f"cross-track error limit {m!r} m outside "
                             f"[{XTE_LIMIT_MIN_M}, {XTE_LIMIT_MAX_M}]")
        return self._nav_setting(proprietary.CMD_SET_XTE_LIMIT, int(round(m)))

    def set_lookahead(self, m: float) -> bool:
        """NAV's line-of-sight lookahead (m, 10..10000; 0: the autopilot's own, from speed and ship length)
        (65301 command 5)."""
        if not (m == 0 or LOOKAHEAD_MIN_M <= m <= LOOKAHEAD_MAX_M):
            raise ValueError(f"lookahead {m!r} m: 0 (automatic) or [{LOOKAHEAD_MIN_M}, {LOOKAHEAD_MAX_M}]")
        return self._nav_setting(proprietary.CMD_SET_LOOKAHEAD, int(round(m)))

    def ack(self) -> bool:
        def send() -> bool:
            if self.via == "n0183":
                self.port.write_line(nmea0183.acn(self.clock(), None, instance=None))  # every alert
                return True
            return self.node.send_payload(proprietary.COMMAND_PGN,
                                          proprietary.encode_command(proprietary.CMD_ACK),
                                          prio=proprietary.PRIORITY)

        ok = self._press(send)
        bits = int(self.ext.get("alarmsUnacked", 0) or 0)
        if bits:
            self._track("ack", "acknowledge", send,
                        lambda: not int(self.ext.get("alarmsUnacked", 0) or 0) & bits)
        else:  # nothing unacknowledged as far as the panel sees: nothing to confirm
            self._pending.pop("ack", None)
        return ok

    # ---- follow-up ----------------------------------------------------------------------------------------
    def _mode(self) -> int | None:
        """The autopilot's mode as its status shows it (65300; the 127237 steering mode before the first)."""
        if "mode" in self.ext:
            return self.ext["mode"]
        sm = self.status.get("steering_mode")
        return None if sm is None else _STEERING_TO_MODE.get(sm)

    def _hts_raw(self) -> int | None:
        v = self.status_raw.get("headingToSteerCourse")
        return None if v is None or v == U16_NA else v

    def _limit_shown(self, field: str, raw: int) -> Callable[[], bool]:
        before = self.status_raw.get(field)

        def shown() -> bool:
            now = self.status_raw.get(field)
            return now == raw or (before is not None and now is not None and now != before)

        return shown

    def follow_up(self) -> bool:
        """Once per control period (module doc): drop what the status confirms, give up what was sent
        `resends` times in vain, send one unconfirmed command again. True when it sent one."""
        pending = self._pending
        pressed, self._pressed = self._pressed, False
        if not pending:
            return False
        for slot, p in list(pending.items()):
            if p.confirmed():
                del pending[slot]
                if p.sends > 1:
                    self.confirmed_after_resend += 1
        now = self.clock()
        sent = False
        for slot, p in list(pending.items()):
            if now - p.since < self.confirm_s - 1e-6:
                continue
            if p.sends > self.resends:
                del pending[slot]
                self.unconfirmed += 1
                self.notes.append(f"bridge panel: {p.what} not confirmed by the autopilot after "
                                  f"{p.sends} sends: given up")
                continue
            if slot == "heading" and self._mode() == 0 and "mode" not in pending:
                del pending[slot]
                self.unconfirmed += 1
                self.notes.append(f"bridge panel: {p.what} not taken: the autopilot is in STANDBY")
                continue
            if pressed or sent:
                continue
            p.send()
            p.sends += 1
            p.since = now
            self.resent += 1
            sent = True
            self.notes.append(f"bridge panel: {p.what} not shown by the autopilot after "
                              f"{self.confirm_s:g} s: sent again ({p.sends} of {self.resends + 1})")
        return sent

    def counters(self) -> dict[str, int]:
        return {"commands": self.sent, "resent": self.resent,
                "confirmed_after_resend": self.confirmed_after_resend, "unconfirmed": self.unconfirmed,
                "pending": len(self._pending)}

    # ---- status -----------------------------------------------------------------------------------------
    def autopilot_address(self) -> int | None:
        return self.node.address_of(self.autopilot_name)

    def service(self, timeout: float = 0.0) -> None:
        if self.port is not None:
            self.lines_in += len(self.port.read_lines())  # the autopilot's HTD, ALR, TXT
        msgs = self.node.poll(timeout)
        if not msgs:
            return
        ap = self.autopilot_address()
        for m in msgs:
            if m.src != ap:
                continue
            pgn = m.pgn
            if pgn == 127237 and m.raw is not None:
                r = m.raw
                self.status_frames += 1
                self.status_raw = r
                self.status = {
                    "steering_mode": r["steeringMode"],
                    "heading_to_steer": None if r["headingToSteerCourse"] == U16_NA
                    else r["headingToSteerCourse"] * _RES,
                    "commanded_rudder": None if r["commandedRudderAngle"] == S16_NA
                    else r["commandedRudderAngle"] * _RES,
                    "rudder_limit": None if r["rudderLimit"] == U16_NA else r["rudderLimit"] * _RES,
                    "rudder_limit_exceeded": r["rudderLimitExceeded"] == 1,
                    "off_heading_limit": None if r["offHeadingLimit"] == U16_NA
                    else r["offHeadingLimit"] * _RES,
                    "off_heading_exceeded": r["offHeadingLimitExceeded"] == 1,
                    "vessel_heading": None if r["vesselHeading"] == U16_NA else r["vesselHeading"] * _RES,
                }
            elif pgn == proprietary.ALARMS_PGN:
                self._wide.alarms(m.payload)
            elif pgn == proprietary.STATUS_PGN:
                dec = proprietary.decode_status(m.payload)
                if dec is None:
                    continue
                d: PanelExt = {**self._wide.status(dec)}
                self.ext_frames += 1
                if self.keep_history and (not self.ext or d["controller"] != self.ext.get("controller")
                                          or d["mode"] != self.ext.get("mode")):
                    self.history.append({"t": m.timestamp, "controller": d["controller"], "mode": d["mode"]})
                d["setpoint_rad"] = d["setpoint"] * _RES
                self.ext = d
            elif pgn == 127245 and m.raw is not None:
                a = m.raw["angleOrder"]
                self.rudder_order = None if a == S16_NA else a * _RES
