"""The chart plotter: an NMEA 2000 node (NAME class 60 Navigation, function 210 ECS) that holds a route, takes
the GNSS fix off the bus and sends the autopilot what a plotter sends for track control.

* The route: waypoints (name, latitude, longitude in degrees, an arrival radius each), legs between
  consecutive waypoints, geodesics on WGS-84 (geographiclib; 129284 Calculation Type "Great Circle"), the
  geometry the stand's route (`stand/route.py`) measures its legs with.
* The fix: 129029 GNSS Position Data (method 0 = no fix), 129025 Position Rapid Update and 129026 COG & SOG
  from any other node on the bus; or GGA / RMC / VTG lines from `fix_port` (an NMEA 0183 GNSS), whichever
  comes. A fix older than `fix_timeout` (3 s) is lost: the plotter then sends its data as invalid (129283
  and 129284 fields "not available", APB / XTE / RMB status V and mode N) until a fix is back.
* On each new fix: the cross-track error to the active leg (m, positive = the vessel to starboard of the
  track: steer to port, as 129283, Signal K's crossTrackError and the "L" of APB / XTE), the distance along
  it, the track's direction abeam the vessel (`bearing_origin_dest`: the geodesic's azimuth at the point
  closest to the vessel; on a rhumb-line chart it would be the leg's one course), the bearing and distance
  from the vessel to the destination, the closing velocity (SOG along that bearing), the arrival (circle:
  within the destination's arrival radius; perpendicular: past the line through it square to the track)
  and then the next leg (`advance`, the waypoint advance of a plotter set to "auto"). The last waypoint
  reached ends the route: 129283 Navigation Terminated, APB arrival flags.
* What it sends, on its clock (`tick()`, called once per control period by the host, sends what is due):
  `via="n2k"`: 129283 and 129284 at 1 Hz, 129285 (the route, as many messages as 223 bytes need, each with
  the route position of its first waypoint in startRps) at start, on every change of the route or active
  waypoint and on an ISO request; `via="n0183"`: APB, XTE, RMB at 1 Hz and RTE (the working route: the
  origin and the waypoints to go) and a WPL per waypoint every `route_every` s (5); `via="both"`: both.
  Waypoint ids on NMEA 0183 are ``WP000``, ``WP001``, ... (the index in the route; 129284's waypoint
  numbers are the same index); the names go in 129285.

The plotter is no firmware: floats, geographiclib, its own clock; it imports nothing of `firmware/`,
`plant_emulator/` or `stand/` (docs/architecture.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypedDict

import can
from geographiclib.geodesic import Geodesic

from bus import nmea0183
from bus.n2k import pgns, systime
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode, ProductInfo

PLOTTER_NAME = make_name("plotter", 0x0D0001)
PLOTTER_ADDRESS = 40
WGS84 = Geodesic.WGS84
NAV_PERIOD = 1.0  #: s: 129283, 129284, APB, XTE, RMB
ROUTE_EVERY = 5.0  #: s: RTE and WPL
FIX_TIMEOUT = 3.0  #: s without a fix: position lost
ARRIVAL_M = 0.1 * nmea0183.NM  #: default arrival radius
_XTE = pgns.PGNS[129283]
_NAV = pgns.PGNS[129284]
_FIX_PGNS = frozenset({129025, 129026, 129029})
_TWO_PI = 2.0 * math.pi


# --- geodesy -----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TrackFix:
    """A position against a leg (geodesic A -> B): distance along it from A of the point abeam (m; < 0 before
    A, > length past B), cross-track error (m, + to starboard of the track), the track's azimuth there (rad
    true), the leg's length (m)."""

    along: float
    xte: float
    azimuth: float
    length: float


def track_fix(lat_a: float, lon_a: float, lat_b: float, lon_b: float, lat: float, lon: float) -> TrackFix:
    """Where (lat, lon) is against the geodesic from A to B (degrees in): the closest point found by
    moving along the line by the along-track part of the distance to it until the step is below 1 mm
    (Baselga and Martinez-Llario's iteration; it converges in two or three steps at sea)."""
    line = WGS84.InverseLine(lat_a, lon_a, lat_b, lon_b)
    length = float(line.s13)
    s = 0.0
    d, delta, azi = 0.0, 0.0, float(line.azi1)
    for _ in range(12):
        p = line.Position(s)
        azi = float(p["azi2"])
        inv = WGS84.Inverse(p["lat2"], p["lon2"], lat, lon)
        d = float(inv["s12"])
        delta = math.radians(float(inv["azi1"]) - azi)
        step = d * math.cos(delta)
        s += step
        if abs(step) < 1e-3:
            break
    p = line.Position(s)
    azi = float(p["azi2"])
    inv = WGS84.Inverse(p["lat2"], p["lon2"], lat, lon)
    d = float(inv["s12"])
    delta = math.radians(float(inv["azi1"]) - azi)
    xte = math.copysign(d, math.sin(delta)) if d > 0 else 0.0
    return TrackFix(s, xte, math.radians(azi) % _TWO_PI, length)


def inverse(lat1: float, lon1: float, lat2: float, lon2: float) -> tuple[float, float]:
    """(distance m, initial bearing rad true 0..2pi) from 1 to 2 (degrees in)."""
    g = WGS84.Inverse(lat1, lon1, lat2, lon2)
    return float(g["s12"]), math.radians(float(g["azi1"])) % _TWO_PI


# --- the route ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RoutePoint:
    """A waypoint of the plotter's route: name, position (deg), arrival radius (m; None: the plotter's)."""

    name: str
    lat: float
    lon: float
    arrival_m: float | None = None


class NavState(TypedDict):
    """`ChartPlotter.nav`: what it sends now, in SI (None: not available)."""

    valid: bool  # a fix and an active leg
    leg: int  # the index of the destination waypoint in the route (origin = leg - 1)
    origin: str
    destination: str
    xte: float | None  # m, + to starboard of the track
    along: float | None  # m from the origin, along the track
    leg_length: float
    bearing_origin_dest: float | None  # rad true: the track's direction abeam the vessel
    bearing_to_dest: float | None  # rad true, from the vessel
    distance_to_dest: float | None  # m
    closing_velocity: float | None  # m/s
    arrived: bool  # inside the destination's arrival circle
    perpendicular: bool  # past the perpendicular through the destination
    terminated: bool  # the last waypoint reached: end of the route


def _wp_id(i: int) -> str:
    return f"WP{i:03d}"


def _clamped(x: float | None, f: pgns.Field) -> int | None:
    """An SI value as the raw integer of field `f`, within its valid range (None: not available)."""
    if x is None or not math.isfinite(x):
        return None
    r = int(round(x / f.resolution))
    if f.unit == "rad" and not f.signed:
        r %= 62832  # 2 pi in 0.0001 rad: a bearing that rounds up to 360 deg is 0
    return max(pgns.min_valid(f), min(pgns.max_valid(f), r))


class ChartPlotter:
    """A chart plotter on `can_bus` (and, with `via` n0183 / both, on the NMEA 0183 line port `port`) with
    `route`; `clock` gives the time (s, epoch: the stand's simulated time)."""

    def __init__(self, can_bus: can.BusABC, clock: Callable[[], float], route: Sequence[RoutePoint], *,
                 port: Any = None, via: str = "n2k", fix_port: Any = None, name: Any = PLOTTER_NAME,
                 address: int = PLOTTER_ADDRESS, arrival_m: float = ARRIVAL_M, route_name: str = "ROUTE",
                 route_id: int = 1, nav_period: float = NAV_PERIOD, route_every: float = ROUTE_EVERY,
                 fix_timeout: float = FIX_TIMEOUT, talker: str = "EC") -> None:
        if via not in ("n2k", "n0183", "both"):
            raise ValueError("via must be n2k, n0183 or both")
        if via != "n2k" and port is None:
            raise ValueError("a plotter sending NMEA 0183 needs a port")
        if len(route) < 2:
            raise ValueError("a route needs at least two waypoints")
        for w in route:
            if not (math.isfinite(w.lat) and math.isfinite(w.lon) and abs(w.lat) <= 90 and abs(w.lon) <= 180):
                raise ValueError(f"waypoint {w.name!r}: position {w.lat}, {w.lon} is not one")
        if not (math.isfinite(arrival_m) and arrival_m > 0):
            raise ValueError(f"arrival radius must be > 0 m, got {arrival_m!r}")
        self.node = N2kNode(can_bus, name, address, clock=clock,
                            product_info=ProductInfo(model_id="steering-stand chart plotter",
                                                     product_code=210))
        self.node.request_handlers[pgns.ROUTE_WP_PGN] = self._on_route_request
        self.clock = clock
        self.port = port
        self.fix_port = fix_port
        self.via = via
        self.talker = talker
        self.route: list[RoutePoint] = list(route)
        self.route_name = route_name
        self.route_id = route_id
        self.arrival_m = arrival_m
        self.nav_period = nav_period
        self.route_every = route_every
        self.fix_timeout = fix_timeout
        self.leg = 1  # the destination's index
        self.terminated = False
        self.lat: float | None = None
        self.lon: float | None = None
        self.cog: float | None = None
        self.sog: float | None = None
        self.fix_t: float | None = None
        self.fixes = 0
        self.fixes_lost = 0  # fixes reported as "no fix" (129029 method 0, GGA quality 0, RMC status V)
        self.nav: NavState = self._empty_nav()
        self.advances: list[dict[str, Any]] = []  # (t, from, to, why) at each waypoint advance
        self.sent: dict[str, int] = {}
        self._sid = 0
        self._next_nav: float | None = None
        self._next_route: float | None = None
        self._route_dirty = True
        self._gate = nmea0183.SentenceGate(sentences={"GGA", "RMC", "VTG"}, talkers=None, clock=clock)

    @property
    def name(self) -> Any:
        return self.node.name

    def start(self) -> None:
        self.node.start()

    # ---- the route --------------------------------------------------------------------------------------
    def arrival_of(self, i: int) -> float:
        a = self.route[i].arrival_m
        return self.arrival_m if a is None else a

    def set_route(self, route: Sequence[RoutePoint], *, leg: int = 1) -> None:
        """A new route (129285 and RTE/WPL go out at the next tick); `leg` the destination's index."""
        if len(route) < 2 or not 1 <= leg < len(route):
            raise ValueError("a route needs at least two waypoints and a leg within it")
        self.route = list(route)
        self.leg = leg
        self.terminated = False
        self._route_dirty = True
        self._update()

    def activate(self, leg: int) -> None:
        """Make `leg` (the destination's index) the active leg, as the operator's "go to"."""
        if not 1 <= leg < len(self.route):
            raise ValueError(f"leg {leg} outside 1..{len(self.route) - 1}")
        self.leg = leg
        self.terminated = False
        self._route_dirty = True
        self._update()

    # ---- the fix ----------------------------------------------------------------------------------------
    def service(self, timeout: float = 0.0) -> None:
        """Read the bus (and `fix_port`): take the fix; recompute on a new position."""
        fresh = False
        for m in self.node.poll(timeout):
            if m.pgn not in _FIX_PGNS or m.raw is None:
                continue
            r = m.raw
            if m.pgn == 129029:
                if r["method"] == 0 or r["latitude"] == pgns.na_value(pgns.PGNS[129029].field("latitude")):
                    self.fixes_lost += 1
                    continue
                fresh |= self._position(r["latitude"] * 1e-16, r["longitude"] * 1e-16)
            elif m.pgn == 129025:
                if r["latitude"] > pgns.S32_MAX or r["longitude"] > pgns.S32_MAX:
                    continue
                fresh |= self._position(r["latitude"] * 1e-7, r["longitude"] * 1e-7)
            else:
                cog, sog = r["cog"], r["sog"]
                if cog <= pgns.U16_MAX and sog <= pgns.U16_MAX and r["cogReference"] == 0:
                    self.cog, self.sog = cog * 1e-4, sog * 0.01
        if self.fix_port is not None:
            for line in self.fix_port.read_lines():
                s = self._gate.feed(line)
                if s is None:
                    continue
                si = nmea0183.to_si(s)
                kind = si["type"]
                if kind == "GGA" and not si["quality"]:
                    self.fixes_lost += 1
                elif kind == "RMC" and not si["valid"]:
                    self.fixes_lost += 1
                elif kind in ("GGA", "RMC") and si["lat"] is not None and si["lon"] is not None:
                    fresh |= self._position(si["lat"], si["lon"])
                if kind in ("RMC", "VTG") and si["cog"] is not None and si["sog"] is not None:
                    self.cog, self.sog = si["cog"], si["sog"]
        if fresh:
            self._update()

    def _position(self, lat: float, lon: float) -> bool:
        if not (math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90 and abs(lon) <= 180):
            return False
        t = self.clock()
        same = (lat, lon) == (self.lat, self.lon) and self.fix_t is not None and t - self.fix_t < 0.5
        self.lat, self.lon, self.fix_t = lat, lon, t
        if not same:
            self.fixes += 1
        return not same  # 129029 and 129025 of one fix: computed once

    def fix_ok(self) -> bool:
        return self.fix_t is not None and self.clock() - self.fix_t <= self.fix_timeout

    # ---- navigation -------------------------------------------------------------------------------------
    def _empty_nav(self) -> NavState:
        a, b = self.route[self.leg - 1], self.route[self.leg]
        return NavState(valid=False, leg=self.leg, origin=a.name, destination=b.name, xte=None, along=None,
                        leg_length=inverse(a.lat, a.lon, b.lat, b.lon)[0], bearing_origin_dest=None,
                        bearing_to_dest=None, distance_to_dest=None, closing_velocity=None, arrived=False,
                        perpendicular=False, terminated=self.terminated)

    def _update(self) -> None:
        if self.lat is None or self.lon is None:
            self.nav = self._empty_nav()
            return
        lat, lon = self.lat, self.lon
        for _ in range(len(self.route)):
            a, b = self.route[self.leg - 1], self.route[self.leg]
            tf = track_fix(a.lat, a.lon, b.lat, b.lon, lat, lon)
            dist, brg = inverse(lat, lon, b.lat, b.lon)
            arrived = dist <= self.arrival_of(self.leg)
            perp = tf.along >= tf.length
            last = self.leg == len(self.route) - 1
            if (arrived or perp) and not last and not self.terminated:
                why = "arrival circle" if arrived else "perpendicular"
                self.advances.append({"t": self.clock(), "from": self.leg, "to": self.leg + 1, "why": why})
                self.leg += 1
                self._route_dirty = True
                continue
            if (arrived or perp) and last and not self.terminated:
                self.terminated = True
                self.advances.append({"t": self.clock(), "from": self.leg, "to": None, "why": "end of route"})
            break
        vmg = None
        if self.sog is not None and self.cog is not None:
            vmg = self.sog * math.cos(self.cog - brg)
        self.nav = NavState(valid=True, leg=self.leg, origin=a.name, destination=b.name, xte=tf.xte,
                            along=tf.along, leg_length=tf.length, bearing_origin_dest=tf.azimuth,
                            bearing_to_dest=brg, distance_to_dest=dist, closing_velocity=vmg, arrived=arrived,
                            perpendicular=perp, terminated=self.terminated)

    # ---- sending ----------------------------------------------------------------------------------------
    def tick(self) -> None:
        """Once per control period: read the bus, then send what is due (module doc)."""
        self.service(0.0)
        now = self.clock()
        if self.nav["valid"] and not self.fix_ok():
            self.nav = {**self._empty_nav(), "leg": self.leg}
        if self._route_dirty and self.via != "n0183" and self.node.claimed:
            self._route_dirty = not self.send_route()
        if self._next_nav is None or now >= self._next_nav - 1e-6:
            if self.node.claimed or self.via == "n0183":
                self._next_nav = (now if self._next_nav is None else self._next_nav) + self.nav_period
                if self._next_nav <= now:
                    self._next_nav = now + self.nav_period
                self._send_nav()
        if self.via != "n2k" and (self._next_route is None or now >= self._next_route - 1e-6):
            self._next_route = now + self.route_every
            self._send_route_0183()

    def _count(self, what: str) -> None:
        self.sent[what] = self.sent.get(what, 0) + 1

    def _send_nav(self) -> None:
        nav = self.nav
        ok = nav["valid"]
        if self.via != "n0183":
            self._sid = (self._sid + 1) % 253
            fx: dict[str, int] = {"sid": self._sid, "xteMode": 0,
                                  "navigationTerminated": int(nav["terminated"])}
            xte = _clamped(nav["xte"] if ok else None, _XTE.field("xte"))
            if xte is not None:
                fx["xte"] = xte
            payload = _XTE.encode(fx)
            if self.node.send_payload(129283, payload):
                self._count("129283")
            dest = self.route[self.leg]
            fields: dict[str, int] = {
                "sid": self._sid, "courseBearingReference": 0, "calculationType": 0,
                "perpendicularCrossed": int(nav["perpendicular"]),
                "arrivalCircleEntered": int(nav["arrived"]),
                "originWaypointNumber": self.leg - 1, "destinationWaypointNumber": self.leg,
                "destinationLatitude": int(round(dest.lat * 1e7)),
                "destinationLongitude": int(round(dest.lon * 1e7)),
            }
            if ok:
                for k, v in (
                    ("distanceToWaypoint", nav["distance_to_dest"]),
                    ("bearingOriginToDestinationWaypoint", nav["bearing_origin_dest"]),
                    ("bearingPositionToDestinationWaypoint", nav["bearing_to_dest"]),
                    ("waypointClosingVelocity", nav["closing_velocity"]),
                ):
                    r = _clamped(v, _NAV.field(k))
                    if r is not None:
                        fields[k] = r
                vmg, dist = nav["closing_velocity"], nav["distance_to_dest"]
                if vmg is not None and dist is not None and vmg > 0.1:
                    days, tod = systime.to_raw(self.clock() + dist / vmg)
                    fields["etaDate"], fields["etaTime"] = days, tod
            if self.node.send_payload(129284, _NAV.encode(fields)):
                self._count("129284")
        if self.via != "n2k":
            o, d = _wp_id(self.leg - 1), _wp_id(self.leg)
            xte_m = nav["xte"] if ok else None
            write = self.port.write_line
            write(nmea0183.apb(xte_m, arrived=nav["arrived"], perpendicular=nav["perpendicular"],
                               bearing_origin_dest=nav["bearing_origin_dest"] if ok else None, dest_id=d,
                               bearing_to_dest=nav["bearing_to_dest"] if ok else None,
                               heading_to_steer=nav["bearing_to_dest"] if ok else None, valid=ok,
                               talker=self.talker))
            write(nmea0183.xte(xte_m, valid=ok, talker=self.talker))
            dest = self.route[self.leg]
            write(nmea0183.rmb(xte_m, origin_id=o, dest_id=d, dest_lat=dest.lat, dest_lon=dest.lon,
                               range_m=nav["distance_to_dest"] if ok else None,
                               bearing_to_dest=nav["bearing_to_dest"] if ok else None,
                               closing_velocity=nav["closing_velocity"] if ok else None,
                               arrived=nav["arrived"] or nav["perpendicular"], valid=ok, talker=self.talker))
            for k in ("APB", "XTE", "RMB"):
                self._count(k)

    def route_messages(self) -> list[bytes]:
        """The route as 129285 payloads: waypoints in order, as many per message as 223 bytes hold."""
        out: list[bytes] = []
        wps = [pgns.RouteWaypoint(i, w.name[:32], int(round(w.lat * 1e7)), int(round(w.lon * 1e7)))
               for i, w in enumerate(self.route)]
        start = 0
        name = self.route_name[:32]
        while start < len(wps):
            n = 1
            while start + n < len(wps) and pgns.route_wp_size(
                    name, [w.name for w in wps[start:start + n + 1]]) <= 223:
                n += 1
            chunk = wps[start:start + n]
            out.append(pgns.encode_route_wp({
                "startRps": start, "databaseId": 0, "routeId": self.route_id, "navigationDirectionInRoute": 0,
                "supplementaryRouteWpDataAvailable": 0}, name, chunk))
            start += n
        return out

    def send_route(self, dst: int = 255) -> bool:
        ok = True
        for p in self.route_messages():
            ok = self.node.send_payload(pgns.ROUTE_WP_PGN, p, dst=dst) and ok
            if ok:
                self._count("129285")
        return ok

    def _on_route_request(self, src: int, dst: int) -> bool:
        return self.send_route()

    def _send_route_0183(self) -> None:
        ids = [_wp_id(i) for i in range(self.leg - 1, len(self.route))]
        for line in nmea0183.rte(self.route_name[:16], ids, working=True, talker=self.talker):
            self.port.write_line(line)
            self._count("RTE")
        for i in range(self.leg - 1, len(self.route)):
            w = self.route[i]
            self.port.write_line(nmea0183.wpl(w.lat, w.lon, _wp_id(i), talker=self.talker))
            self._count("WPL")

    def counters(self) -> dict[str, int]:
        return {"fixes": self.fixes, "fixes_lost": self.fixes_lost, "advances": len(self.advances),
                **{f"sent_{k}": v for k, v in sorted(self.sent.items())}}
