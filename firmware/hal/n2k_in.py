"""NMEA 2000 input driver: bus messages -> validated wire-unit samples and commands in the `InputLatch`.

Handled PGNs (raw integers through `bus.n2k.pgns.decode_raw`, no floats):

| PGN | use | validation |
|---|---|---|
| 127250 Vessel Heading | heading (`--heading-from n2k`) | reference True, not n/a/error, 0..62831, new SID |
| 127251 Rate of Turn | rate of turn (`--heading-from n2k`) | not n/a or error, within ±1 rad/s, new SID |
| 128259 Speed | speed through water (`--speed-from n2k`) | not n/a or error, 0..30 m/s, SID not repeated |
| 127245 Rudder | rudder feedback (Position, instance 0) | not n/a or error, within ±45° |
| 127237 Heading/Track control | operator commands, only from accepted sources | fields n/a = no change |
| 65301 (proprietary, `bus.n2k.proprietary`) | ack, change heading, sea trial; accepted sources | ours |
| 129283 Cross Track Error | NAV: cross-track error (+ starboard) | not n/a/error/terminated, new SID |
| 129284 Navigation Data | NAV: track, bearing, distance, arrival | True, not n/a/error, new SID |
| 129285 Route/WP Information | NAV: the route, the next leg's bearing (`route.py`) | not n/a, ±90°/±180° |
| 60928 ISO Address Claim | address -> NAME table for the command policy (or the node's own table) | |
| 126992 System Time | the lockstep tick (handled by the node) | |

A repeated SID from the same source means the same sample again (a duplicated frame or a frozen sensor
cycle): it is dropped as stale. Undecodable payloads (too short) are dropped and counted as
`n2k.undecodable`.

127237 as a command (from the panel): Steering Mode 5 = NAV (track control: the plotter's track), 3 or 4 =
engage (heading control), 0..2 = standby
(main steering / follow-up / non-follow-up: the helm takes over), 7 = no change; Heading-To-Steer,
Rudder Limit and Off-Heading Limit, when available, set those. Turn orders (issue 12): Rate of Turn Order
(magnitude, 3.125e-5 rad/s, at most 1 rad/s) sets the preset rate of turn, Radius of Turn Order (magnitude,
m, 50..30000) the preset radius, Turn Mode 1 (turn rate controlled) / 2 (radius controlled) which of the
two the turns use (0, rudder limit controlled, is not supported: counted `command.unsupported`, no change);
Commanded Rudder Direction 1 (starboard) / 2 (port) with a heading to steer: the autopilot turns that way to
it (the long way if need be), 0 (no order) or n/a: the short way. Applied in the order limits, turn orders,
mode, heading, so that "engage on 090°, radius 1500 m, to port" in one frame does all of it. A field n/a
is no change; the error and reserved values and anything out of range are dropped and counted
(`command.range`), the other fields of the frame still apply; a heading with a direction of 3..6 is dropped.
"""

from __future__ import annotations

from typing import Any

from bus.n2k import proprietary
from bus.n2k.pgns import DecodeError, decode_raw, decode_route_wp
from firmware.hal import wire
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.route import ROUTE_MAX, WP_ID_NA, RouteTable, position_ok

PGN_HEADING = 127250
PGN_ROT = 127251
PGN_SPEED = 128259
PGN_RUDDER = 127245
PGN_HTC = 127237
PGN_XTE = 129283
PGN_NAV = 129284
PGN_ROUTE = 129285
PGN_CLAIM = 60928
PGN_TIME = 126992

_NO_SID = 255


class N2kInput:
    """Feeds NMEA 2000 messages into an `InputLatch`; `heading`/`speed` say which quantities it owns."""

    def __init__(self, latch: InputLatch, codes: Any, policy: AcceptPolicy, *, heading: bool,
                 speed: bool, rudder: bool = True, name_table: dict[int, int] | None = None,
                 track: bool = True) -> None:
        self.latch = latch
        self.codes = codes
        self.policy = policy
        # source address -> NAME value, from the claims seen (pass N2kNode.claimer.table to share it)
        self.name_of: dict[int, int] = {} if name_table is None else name_table
        self.unknown_source = False  # a command came from an address with no claim seen: ask for claims
        self.last_sid: dict[tuple[int, int], int] = {}
        self.handlers: dict[int, Any] = {PGN_CLAIM: self._claim, PGN_HTC: self._htc,
                                         proprietary.COMMAND_PGN: self._proprietary_cmd}
        if heading:
            self.handlers[PGN_HEADING] = self._heading
            self.handlers[PGN_ROT] = self._rot
        if speed:
            self.handlers[PGN_SPEED] = self._speed
        if rudder:
            self.handlers[PGN_RUDDER] = self._rudder
        if track:
            self.handlers[PGN_XTE] = self._xte
            self.handlers[PGN_NAV] = self._nav
            self.handlers[PGN_ROUTE] = self._route
        #: the route's waypoints from 129285: id -> (lat, lon) in 1e-7 deg, at most ROUTE_MAX (the next leg)
        self.route = RouteTable()

    def feed(self, pgn: int, src: int, payload: bytes, raw: dict[str, int] | None = None) -> None:
        """One message; `raw` = its decoded raw fields if the caller has them (N2kMessage.raw)."""
        h = self.handlers.get(pgn)
        if h is None:
            return
        try:
            # 129285's waypoints are not in a raw record (variable length): its handler takes the payload
            h(src, payload if raw is None or pgn == PGN_ROUTE else raw)
        except (DecodeError, KeyError, ValueError, TypeError):  # short payloads, malformed raw records
            self.latch.drop("n2k.undecodable", f"PGN {pgn} from {src}: {bytes(payload).hex()}")

    # ---- helpers ----------------------------------------------------------------------------------------
    def _stale(self, pgn: int, src: int, sid: int) -> bool:
        if sid == _NO_SID:
            return False
        key = (pgn, src)
        if self.last_sid.get(key) == sid:
            return True
        self.last_sid[key] = sid
        return False

    # ---- sensors ----------------------------------------------------------------------------------------
    def _heading(self, src: int, payload: Any) -> None:
        f = payload if type(payload) is dict else decode_raw(PGN_HEADING, payload)
        h = f["heading"]
        if h == wire.U16_NA:
            self.latch.drop("heading.na")
        elif h == wire.U16_ERR:
            self.latch.drop("heading.error")
        elif f["reference"] != 0:
            self.latch.drop("heading.reference", f"reference {f['reference']} (not True)")
        elif self._stale(PGN_HEADING, src, f["sid"]):
            self.latch.drop("heading.stale", f"SID {f['sid']} repeated by {src}")
        else:
            self.latch.offer_heading(h)

    def _rot(self, src: int, payload: Any) -> None:
        f = payload if type(payload) is dict else decode_raw(PGN_ROT, payload)
        r = f["rate"]
        if r == wire.S32_NA:
            self.latch.drop("rot.na")
        elif r == wire.S32_ERR:
            self.latch.drop("rot.error")
        elif self._stale(PGN_ROT, src, f["sid"]):
            self.latch.drop("rot.stale", f"SID {f['sid']} repeated by {src}")
        else:
            self.latch.offer_rot(r)

    def _speed(self, src: int, payload: Any) -> None:
        f = payload if type(payload) is dict else decode_raw(PGN_SPEED, payload)
        v = f["speedWaterReferenced"]
        if v == wire.U16_NA:
            self.latch.drop("stw.na")
        elif v == wire.U16_ERR:
            self.latch.drop("stw.error")
        elif self._stale(PGN_SPEED, src, f["sid"]):
            self.latch.drop("stw.stale", f"SID {f['sid']} repeated by {src}")
        else:
            self.latch.offer_stw(v)

    def _rudder(self, src: int, payload: Any) -> None:
        f = payload if type(payload) is dict else decode_raw(PGN_RUDDER, payload)
        if f["instance"] != 0:
            return
        p = f["position"]
        if p == wire.S16_NA:
            # an order frame (another autopilot, or a follow-up lever): not feedback
            self.latch.drop("rudder.na")
        elif p == wire.S16_ERR:
            self.latch.drop("rudder.error")
        else:
            self.latch.offer_rudder(p)

    # ---- the chart plotter's track (NAV mode, issue 19) ---------------------------------------------------
    def _xte(self, src: int, payload: Any) -> None:
        f = payload if type(payload) is dict else decode_raw(PGN_XTE, payload)
        x = f["xte"]
        if x == wire.S32_NA:
            self.latch.drop("xte.na")
        elif x == wire.S32_ERR:
            self.latch.drop("xte.error")
        elif f["navigationTerminated"] == 1:
            self.latch.drop("xte.terminated")
        elif self._stale(PGN_XTE, src, f["sid"]):
            self.latch.drop("xte.stale", f"SID {f['sid']} repeated by {src}")
        else:
            self.latch.offer_xte(x)

    def _nav(self, src: int, payload: Any) -> None:
        f = payload if type(payload) is dict else decode_raw(PGN_NAV, payload)
        btk = f["bearingOriginToDestinationWaypoint"]
        bwp = f["bearingPositionToDestinationWaypoint"]
        dist = f["distanceToWaypoint"]
        if btk == wire.U16_NA or bwp == wire.U16_NA or dist == wire.U32_NA:
            self.latch.drop("nav.na")
        elif btk > wire.HEADING_MAX or bwp > wire.HEADING_MAX or dist > wire.U32_MAX:
            self.latch.drop("nav.error", f"{btk} {bwp} {dist}")
        elif f["courseBearingReference"] != 0:
            self.latch.drop("nav.reference", f"reference {f['courseBearingReference']} (not True)")
        elif self._stale(PGN_NAV, src, f["sid"]):
            self.latch.drop("nav.stale", f"SID {f['sid']} repeated by {src}")
        else:
            arrival = 1 if f["arrivalCircleEntered"] == 1 else 0
            arrival |= 2 if f["perpendicularCrossed"] == 1 else 0
            # beyond 168 km the distance is clamped (no turn is that far ahead)
            self.latch.offer_nav(btk, bwp, min(dist, wire.DIST_MAX), self._next_leg(f), arrival)

    def _next_leg(self, f: dict[str, int]) -> int | None:
        """The bearing of the leg after the destination, from the route (129285) when it holds both ends
        (`firmware.hal.route`: integers only, the C node's function bit for bit)."""
        return self.route.next_leg(f["destinationWaypointNumber"])

    def _route(self, src: int, payload: Any) -> None:
        info = decode_route_wp(bytes(payload))
        if info.header.get("startRps", 0) == 0:
            self.route.clear()
        for w in info.waypoints:
            if w.wp_id == WP_ID_NA or w.latitude == wire.S32_NA or w.longitude == wire.S32_NA:
                self.latch.drop("route.na", f"waypoint {w.wp_id}")
            elif not position_ok(w.latitude, w.longitude):
                self.latch.drop("route.range", f"waypoint {w.wp_id}: {w.latitude}, {w.longitude} (1e-7 deg)")
            elif not self.route.put(w.wp_id, w.latitude, w.longitude):
                self.latch.drop("route.full", f"waypoint {w.wp_id}: the table holds {ROUTE_MAX}")
        self.latch.accepted["route"] += 1

    # ---- network management -----------------------------------------------------------------------------
    def _claim(self, src: int, payload: bytes) -> None:
        if len(payload) < 8:
            raise DecodeError("short claim")
        name = int.from_bytes(payload[:8], "little")
        for a, n in list(self.name_of.items()):
            if n == name and a != src:
                del self.name_of[a]
        if src <= 251:
            self.name_of[src] = name
        else:
            for a in [a for a, n in self.name_of.items() if n == name]:
                del self.name_of[a]

    # ---- commands ---------------------------------------------------------------------------------------
    def _source_ok(self, src: int, what: str) -> bool:
        if self.policy.n2k_ok(src, self.name_of):
            return True
        name = self.name_of.get(src)
        if name is None:
            self.unknown_source = True
        who = f"address {src}" + (f" (NAME 0x{name:016X})" if name is not None else " (no claim seen)")
        self.latch.ignore_command(f"n2k.{what}", f"{what} from {who}")
        return False

    def _htc(self, src: int, payload: Any) -> None:
        if not self._source_ok(src, "127237"):
            return
        f = payload if type(payload) is dict else decode_raw(PGN_HTC, payload)
        c = self.codes
        off = self.latch.offer_command
        rl = f["rudderLimit"]
        if rl < wire.U16_ERR - 1:
            if rl <= wire.RUDDER_MAX:
                off(c.SET_RUDDER_LIMIT, rl)
            else:
                self.latch.drop("command.range", f"rudder limit {rl}")
        ohl = f["offHeadingLimit"]
        if ohl < wire.U16_ERR - 1:
            if ohl <= wire.HEADING_FULL // 2:
                off(c.SET_OFF_HEADING_LIMIT, ohl)
            else:
                self.latch.drop("command.range", f"off-heading limit {ohl}")
        self._turn_orders(f)
        mode = f["steeringMode"]
        if mode == 5:
            off(c.NAV, 0)  # Track Control: NAV mode (the plotter's track)
        elif mode in (3, 4):
            off(c.ENGAGE, 0)
        elif mode in (0, 1, 2):
            off(c.STANDBY, 0)
        hts = f["headingToSteerCourse"]
        if hts != wire.U16_NA:
            dirn = f["commandedRudderDirection"]
            if hts > wire.HEADING_MAX:
                self.latch.drop("command.range", f"heading to steer {hts}")
            elif dirn in (0, 7):
                off(c.SET_HEADING, hts)
            elif dirn == 1:
                off(c.SET_HEADING_STBD, hts)
            elif dirn == 2:
                off(c.SET_HEADING_PORT, hts)
            else:
                self.latch.drop("command.range", f"commanded rudder direction {dirn}")

    def _turn_orders(self, f: dict[str, int]) -> None:
        """127237's rate of turn, radius and turn mode (in that order: the presets before the mode)."""
        c = self.codes
        off = self.latch.offer_command
        rot = f["rateOfTurnOrder"]
        if rot != wire.S16_NA:
            r = abs(rot) * wire.ROT_ORDER_SCALE
            if rot >= wire.S16_ERR - 1 or not 0 < r <= wire.ROT_MAX:
                self.latch.drop("command.range", f"rate of turn order {rot}")
            else:
                off(c.SET_ROT, r)
        rad = f["radiusOfTurnOrder"]
        if rad != wire.S16_NA:
            if rad >= wire.S16_ERR - 1 or not wire.RADIUS_MIN <= abs(rad) <= wire.RADIUS_MAX:
                self.latch.drop("command.range", f"radius of turn order {rad}")
            else:
                off(c.SET_RADIUS, abs(rad))
        tm = f["turnMode"]
        if tm == 1:
            off(c.SET_TURN_MODE, c.TURN_RATE)
        elif tm == 2:
            off(c.SET_TURN_MODE, c.TURN_RADIUS)
        elif tm == 0:
            self.latch.drop("command.unsupported", "turn mode 0 (rudder limit controlled)")
        elif tm != 7:
            self.latch.drop("command.range", f"turn mode {tm}")

    def _proprietary_cmd(self, src: int, payload: bytes) -> None:
        cmd = proprietary.decode_command(payload)
        if cmd is None:
            return  # another manufacturer's proprietary frame: not ours
        if not self._source_ok(src, "command"):
            return
        code, arg = cmd
        if code == proprietary.CMD_ACK:
            self.latch.offer_command(self.codes.ACK, 0)
        elif code == proprietary.CMD_CHANGE_HEADING:
            self.latch.offer_command(self.codes.CHANGE_HEADING, arg)
        elif code == proprietary.CMD_TRIAL:
            self.latch.offer_command(self.codes.TRIAL, arg)
        else:
            self.latch.drop("command.unknown", f"proprietary command {code}")
