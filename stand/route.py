"""The paper's voyage Oran -> Barcelona -> La Spezia -> Tunis, its navigator and its speed profile.

Geodesy is WGS-84 (Karney, geographiclib). Headings here are TRUE BEARINGS, clockwise from North (the
project's convention). The paper (Hammoud) gives its leg "headings" as math angles, counter-clockwise
from East
(70.4 deg, 28.4 deg, -86.1 deg); they are converted exactly once, here, by ``bearing = 90 deg - theta``
(:func:`paper_angle_to_bearing`): 19.6 deg, 61.6 deg, 176.1 deg, within 1 deg of the geodesic initial bearings
(20.5 deg, 61.5 deg, 177.0 deg).

The waypoints come from ../shared/reference/route.md section 6: harbour entrances and intermediate points
that keep the track off land (the gulf of La Spezia, east of Gorgona, between Capraia and Elba, NE of Cap
Farina). They are approximate and NOT from a chart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypedDict

from geographiclib.geodesic import Geodesic

WGS84 = Geodesic.WGS84


def paper_angle_to_bearing(theta_deg: float) -> float:
    """The paper's counter-clockwise-from-East angle -> true bearing (clockwise from North), 0..360."""
    return (90.0 - theta_deg) % 360.0


@dataclass(frozen=True)
class Waypoint:
    name: str
    lat: float
    lon: float
    port: bool = False  # a port: the end of a leg


# Port reference points (route.md section 1) and the waypoints of section 6.
ORAN = Waypoint("Oran", 35.70528, -0.64167, port=True)
BARCELONA = Waypoint("Barcelona", 41.35000, 2.16667, port=True)
LA_SPEZIA = Waypoint("La Spezia", 44.099197, 9.830854, port=True)
TUNIS = Waypoint("Tunis", 36.81806, 10.30500, port=True)

CROSSING: tuple[Waypoint, ...] = (
    ORAN,
    Waypoint("Oran entrance", 35.713, -0.630),
    Waypoint("Barcelona entrance", 41.370, 2.190),
    BARCELONA,
    Waypoint("Gulf of La Spezia mouth", 44.020, 9.900),
    Waypoint("Diga foranea west passage", 44.062, 9.840),
    LA_SPEZIA,
    Waypoint("Diga foranea west passage", 44.062, 9.840),
    Waypoint("Gulf of La Spezia mouth", 44.020, 9.900),
    Waypoint("East of Gorgona", 43.430, 10.050),
    Waypoint("Between Capraia and Elba", 42.750, 9.950),
    Waypoint("NE of Cap Farina", 37.300, 10.500),
    Waypoint("Gulf of Tunis", 36.840, 10.420),
    TUNIS,
)

#: one leg of the paper's crossing (functional form: "from" is a keyword)
PaperLeg = TypedDict("PaperLeg", {"from": str, "to": str, "distance_km": float, "angle_deg": float,
                                  "time_h": float})


# The paper's figures per leg: distance (km), angle (counter-clockwise from East, deg), time (h).
PAPER_LEGS: tuple[PaperLeg, ...] = (
    {"from": "Oran", "to": "Barcelona", "distance_km": 648.0, "angle_deg": 70.4, "time_h": 16.0},
    {
        "from": "Barcelona",
        "to": "La Spezia",
        "distance_km": 699.0,
        "angle_deg": 28.4,
        "time_h": 20.0 + 32 / 60,
    },
    {"from": "La Spezia", "to": "Tunis", "distance_km": 802.0, "angle_deg": -86.1, "time_h": 19.0 + 28 / 60},
)


def inverse(lat1: float, lon1: float, lat2: float, lon2: float) -> tuple[float, float, float]:
    """(distance m, initial true bearing deg 0..360, final true bearing deg 0..360)."""
    g = WGS84.Inverse(lat1, lon1, lat2, lon2)
    return g["s12"], g["azi1"] % 360.0, g["azi2"] % 360.0


def direct(lat: float, lon: float, bearing_deg: float, dist_m: float) -> tuple[float, float]:
    g = WGS84.Direct(lat, lon, bearing_deg, dist_m)
    return g["lat2"], g["lon2"]


def legs(waypoints: tuple[Waypoint, ...] | list[Waypoint]) -> list[list[Waypoint]]:
    """Split a route at its ports: each leg runs from one port to the next, both included."""
    out: list[list[Waypoint]] = []
    cur: list[Waypoint] = []
    for wp in waypoints:
        cur.append(wp)
        if wp.port and len(cur) > 1:
            out.append(cur)
            cur = [wp]
    if len(cur) > 1:
        out.append(cur)
    return out


def leg_distance_m(leg: list[Waypoint]) -> float:
    return sum(inverse(a.lat, a.lon, b.lat, b.lon)[0] for a, b in zip(leg, leg[1:], strict=False))


def one_leg(waypoints: tuple[Waypoint, ...] | list[Waypoint], n: int) -> list[Waypoint]:
    """Leg n (1-based) of a route, port to port."""
    ls = legs(waypoints)
    if not 1 <= n <= len(ls):
        raise ValueError(f"leg must be 1..{len(ls)}, got {n}")
    return list(ls[n - 1])


# A shortened route (``scaled``) keeps no waypoint closer than MIN_SEGMENT_M to the one before it or to its
# leg's port: the container ship's turning circle at its 10 deg rudder limit is 1-1.5 km in radius. Its
# arrival circle is at least SHORT_ARRIVAL_M, so the ship puts the wheel over before the port instead of
# overshooting the turn by a turning radius.
MIN_SEGMENT_M = 5000.0
SHORT_ARRIVAL_M = 1000.0
DEFAULT_ROT_DEG_S = 0.3  # the firmware's preset rate of turn (firmware.settings.Settings.rot)


def short_arrival_m(waypoints: list[Waypoint], scale: float, arrival_radius_m: float) -> float:
    """The arrival circle of a route shortened to ``scale``: the scenario's, shrunk with the route but at
    least SHORT_ARRIVAL_M (or a tenth of the shortest leg, if less, and never under 200 m)."""
    if scale >= 1.0:
        return arrival_radius_m
    shortest = min((leg_distance_m(leg) for leg in legs(waypoints)), default=0.0)
    floor = min(SHORT_ARRIVAL_M, max(200.0, 0.1 * shortest))
    return min(arrival_radius_m, max(arrival_radius_m * scale * 5, floor))


def turn_radius_m(speed_m_s: float, rot_deg_s: float | None) -> float:
    """The radius of a turn at the autopilot's preset rate of turn: speed / rate."""
    return speed_m_s / math.radians(rot_deg_s or DEFAULT_ROT_DEG_S)


def scaled(
    waypoints: tuple[Waypoint, ...] | list[Waypoint], scale: float, min_segment_m: float = MIN_SEGMENT_M
) -> list[Waypoint]:
    """The same route with every segment shortened to ``scale`` of its length, bearings kept.

    Starts at the first waypoint and chains the segments, so the course changes stay those of the voyage.
    For quick tests (``stand crossing --duration-scale``); scale 1 returns the route itself.

    A waypoint that the shortening brings closer than ``min_segment_m`` to the waypoint kept before it or to
    its leg's port is left out (the ports are always kept): at 1 % the harbour approaches (1.5-11 km) would
    be 15-110 m long, far inside the ship's turning circle, and the ship would circle them hard over. So a
    shortened leg sails from port to port by the waypoints that fit it; its length is the sum of the kept
    segments (``leg_distance_m``), a little shorter than ``scale`` times the voyage's leg.
    """
    if scale >= 1.0:
        return list(waypoints)
    chained = [waypoints[0]]
    lat, lon = waypoints[0].lat, waypoints[0].lon
    for a, b in zip(waypoints, waypoints[1:], strict=False):
        dist, az, _ = inverse(a.lat, a.lon, b.lat, b.lon)
        lat, lon = direct(lat, lon, az, dist * scale)
        chained.append(Waypoint(b.name, lat, lon, b.port))
    out = [chained[0]]
    for i, wp in enumerate(chained[1:], start=1):
        if wp.port or i == len(chained) - 1:
            out.append(wp)
            continue
        port = next(w for w in chained[i:] if w.port or w is chained[-1])
        prev = out[-1]
        if (
            inverse(prev.lat, prev.lon, wp.lat, wp.lon)[0] >= min_segment_m
            and inverse(wp.lat, wp.lon, port.lat, port.lon)[0] >= min_segment_m
        ):
            out.append(wp)
    return out


# --- speed profile ---------------------------------------------------------------------------------------

# Fractions of U_nom by leg, chosen so that the paper's four controller bands (<=0.5, 0.5-0.8, 0.8-1.2,
# >1.2 U_nom) are all used, as in the paper's Figure 9: slow ahead (0.4 U_nom, controller 1) in the harbour
# approaches; legs 1 and 3 at sea speed in the controller-3 band (the paper's implied 0.88 and 0.90 U_nom)
# with a fast stretch (1.3 U_nom, controller 4) in the middle of leg 1 and leg 3; leg 2 in the controller-2
# band (0.74 U_nom, as the paper's 20 h 32 min implies).
HARBOUR_KM = 12.0  # slow-ahead zone around each port
SEA_FRACTION = (0.88, 0.74, 0.90)
FAST_FRACTION = 1.3
FAST_SPAN = (0.35, 0.55)  # share of the leg's distance sailed at FAST_FRACTION (legs 1 and 3)
HARBOUR_FRACTION = 0.4


@dataclass
class SpeedProfile:
    """Speed order as a function of the leg and the distance sailed along it."""

    u_nom: float
    kind: str = "paper"  # "paper" or "constant"
    harbour_m: float = HARBOUR_KM * 1000.0

    def fraction(self, leg: int, along_m: float, leg_m: float) -> float:
        if self.kind == "constant":
            return 1.0
        to_go = leg_m - along_m
        if along_m < self.harbour_m or to_go < self.harbour_m:
            return HARBOUR_FRACTION
        share = along_m / leg_m if leg_m > 0 else 0.0
        if leg != 1 and FAST_SPAN[0] <= share < FAST_SPAN[1]:
            return FAST_FRACTION
        return SEA_FRACTION[leg % len(SEA_FRACTION)]

    def order(self, leg: int, along_m: float, leg_m: float) -> float:
        return self.fraction(leg, along_m, leg_m) * self.u_nom


# --- the navigator ---------------------------------------------------------------------------------------


@dataclass
class Order:
    """What the officer of the watch does: a new heading and/or a new speed order, and why."""

    heading_deg: float | None = None
    speed_m_s: float | None = None
    note: str = ""


@dataclass
class LegRecord:
    index: int
    start: str
    end: str
    planned_m: float
    t_start: float
    t_end: float | None = None


@dataclass
class Navigator:
    """Gives the heading to the next waypoint and, on arrival inside the arrival circle, the next one.

    It also gives the speed order from a :class:`SpeedProfile` (when one is set) and keeps the legs' start
    and end times. ``update`` is called with the position at most every few seconds; it returns an ``Order``
    only when something changes, as the officer of the watch turns the preset-heading knob.
    """

    waypoints: list[Waypoint]
    arrival_radius_m: float = 2000.0
    profile: SpeedProfile | None = None
    reorder_deg: float = 1.0  # re-aim at the waypoint when the bearing to it drifts this much (current)
    leg_offset: int = 0  # the voyage's leg number of the first leg (a one-leg run: stand crossing --leg)
    # The ship's turning radius in the course changes, m: given, the navigator puts the wheel over before a
    # waypoint, at the distance the turn needs (radius * tan(change / 2), at most 45 % of the segments
    # either side), instead of at the arrival circle. None: on the arrival circle (the whole crossing).
    turn_radius_m: float | None = None
    target: int = 1
    leg: int = 0
    along_m: float = 0.0
    done: bool = False
    legs: list[LegRecord] = field(default_factory=list)
    _heading: float | None = None
    _speed: float | None = None
    _leg_m: list[float] = field(default_factory=list)
    #: `inverse` between two waypoints, kept (the route's own geodesics: the same floats every update)
    _seg: dict[tuple[float, float, float, float], tuple[float, float, float]] = field(default_factory=dict)
    _last: tuple[float, float] | None = None
    _abeam: tuple[Waypoint, float] | None = None  # a port left at the wheel-over, and the closest yet to it

    @property
    def heading(self) -> float | None:
        """The heading the navigator last ordered, deg true (None before the first order, or on arrival)."""
        return self._heading

    def __post_init__(self) -> None:
        if len(self.waypoints) < 2:
            raise ValueError("a route needs at least two waypoints")
        self._leg_m = [leg_distance_m(leg) for leg in legs(self.waypoints)]
        first = self.waypoints[0]
        self.legs.append(LegRecord(0, first.name, self._next_port_name(0), self._leg_m[0], 0.0))

    def _between(self, a: Waypoint, b: Waypoint) -> tuple[float, float, float]:
        """`inverse(a, b)` of two waypoints, computed once (geographiclib's `Inverse` is a pure function)."""
        key = (a.lat, a.lon, b.lat, b.lon)
        got = self._seg.get(key)
        if got is None:
            got = self._seg[key] = inverse(a.lat, a.lon, b.lat, b.lon)
        return got

    def arrival_m(self, i: int) -> float:
        """The distance from waypoint i at which the navigator takes it as reached (the wheel-over point)."""
        if self.turn_radius_m is not None and i == len(self.waypoints) - 1:
            return max(200.0, self.arrival_radius_m / 4.0)  # the voyage's end: no turn to make there
        if self.turn_radius_m is None or not 0 < i < len(self.waypoints) - 1:
            return self.arrival_radius_m
        a, b, c = self.waypoints[i - 1], self.waypoints[i], self.waypoints[i + 1]
        d_in, _, course_in = self._between(a, b)
        d_out, course_out, _ = self._between(b, c)
        change = abs((course_out - course_in + 180.0) % 360.0 - 180.0)
        wheel_over = self.turn_radius_m * math.tan(math.radians(min(change, 150.0)) / 2.0)
        return max(self.arrival_radius_m, min(wheel_over, 0.45 * d_in, 0.45 * d_out))

    def _next_port_name(self, start: int) -> str:
        for wp in self.waypoints[start + 1 :]:
            if wp.port:
                return wp.name
        return self.waypoints[-1].name

    @property
    def record_leg(self) -> int:
        """The leg a sample of the run belongs to: the current one, or, between the wheel-over before a port
        and the ship passing it, the one that ends there (the legs' distances and times agree)."""
        return self.leg - 1 if self._abeam is not None else self.leg

    @property
    def leg_lengths_m(self) -> list[float]:
        return list(self._leg_m)

    def initial_heading_deg(self) -> float:
        a, b = self.waypoints[0], self.waypoints[1]
        return inverse(a.lat, a.lon, b.lat, b.lon)[1]

    def update(self, t: float, lat: float, lon: float, steady: bool = True) -> Order | None:
        """The position at time t; an Order when the heading or the speed order changes.

        ``steady``: the ship has steadied on the last heading order (the officer of the watch sees it on the
        display, `stand.watch`). A re-aim at the waypoint waits for it, as an officer lets the turn finish
        before he corrects the course: a heading order stepping while the turn still runs (or while the
        ship still swings onto the new course) gives the autopilot a new target mid-manoeuvre. Arrivals
        (the next waypoint's course) never wait."""
        if self.done:
            return None
        if self._last is not None:
            self.along_m += inverse(self._last[0], self._last[1], lat, lon)[0]
        self._last = (lat, lon)
        if self._abeam is not None:
            # the wheel went over before a port: the leg ends where the ship passes it (abeam, the closest
            # it comes), so the one leg does not lose and the next gain the distance of the turn
            port, best = self._abeam
            d = inverse(lat, lon, port.lat, port.lon)[0]
            if d < best:
                self.legs[-2].t_end = self.legs[-1].t_start = t
                self._abeam = (port, d)
            else:
                self._abeam = None
        note = ""
        wp = self.waypoints[self.target]
        dist, bearing, _ = inverse(lat, lon, wp.lat, wp.lon)
        # Arrival: inside the circle, or past the waypoint (the bearing to it is more than 90 deg off the
        # course; a ship that misses the circle by a little does not turn back for it).
        passed = (
            self._heading is not None
            and dist < 4 * self.arrival_m(self.target)
            and abs((bearing - self._heading + 180.0) % 360.0 - 180.0) > 90.0
        )
        while dist < self.arrival_m(self.target) or passed:
            passed = False
            note = f"arrived at {wp.name}"
            last = self.target == len(self.waypoints) - 1
            if wp.port or last:
                self.legs[-1].t_end = t
                if last:
                    self.done = True
                    self._heading = None
                    return Order(None, 0.0, f"arrived at {wp.name}: end of the voyage")
                self.leg += 1
                self.along_m = 0.0
                self.legs.append(
                    LegRecord(self.leg, wp.name, self._next_port_name(self.target), self._leg_m[self.leg], t)
                )
                self._abeam = (wp, dist) if self.turn_radius_m is not None else None
            self.target += 1
            wp = self.waypoints[self.target]
            dist, bearing, _ = inverse(lat, lon, wp.lat, wp.lon)
        order = Order(note=note)
        if self._heading is None or abs((bearing - self._heading + 180.0) % 360.0 - 180.0) >= (
            0.0 if note else self.reorder_deg
        ):
            if note and self.turn_radius_m is not None and self.target >= 1:
                # a planned wheel-over: the next segment's course, once (the turn at the planned radius ends
                # on the segment; the bearing from the wheel-over point would be off by the turn's geometry
                # and need re-aims while the ship turns)
                a, b = self.waypoints[self.target - 1], self.waypoints[self.target]
                order.heading_deg = round(self._between(a, b)[1], 1) % 360.0
                self._heading = order.heading_deg
            elif note or self._heading is None or (steady and dist > 3 * self.arrival_radius_m):
                order.heading_deg = round(bearing, 1) % 360.0
                self._heading = order.heading_deg
                if not note:
                    order.note = f"course to {wp.name}"
        if self.profile is not None:
            # progress along the route (not the distance sailed, which loops and drift make longer)
            leg_m = self._leg_m[self.leg]
            done_m = min(max(leg_m - self.leg_to_go_m(lat, lon), 0.0), leg_m)
            speed = self.profile.order(self.leg + self.leg_offset, done_m, leg_m)
            if self._speed is None or abs(speed - self._speed) > 1e-6:
                order.speed_m_s = speed
                self._speed = speed
        if order.heading_deg is None and order.speed_m_s is None:
            return None
        return order

    def append(self, wp: Waypoint) -> None:
        """A waypoint added on the way (a scenario's waypoint event): the voyage goes on to it."""
        self.waypoints.append(wp)
        self._leg_m[-1] += inverse(self.waypoints[-2].lat, self.waypoints[-2].lon, wp.lat, wp.lon)[0]
        self.legs[-1].planned_m = self._leg_m[-1]
        if self.done:
            self.done = False
            self.target = len(self.waypoints) - 1
            self.legs[-1].t_end = None

    def leg_to_go_m(self, lat: float, lon: float) -> float:
        """Distance to go along the route to the end of the current leg (the next port)."""
        wp = self.waypoints[self.target]
        total = inverse(lat, lon, wp.lat, wp.lon)[0]
        i = self.target
        while not self.waypoints[i].port and i < len(self.waypoints) - 1:
            total += self._between(self.waypoints[i], self.waypoints[i + 1])[0]
            i += 1
        return total

    def distance_to_go_m(self, lat: float, lon: float) -> float:
        wp = self.waypoints[self.target]
        total = inverse(lat, lon, wp.lat, wp.lon)[0]
        for a, b in zip(self.waypoints[self.target :], self.waypoints[self.target + 1 :], strict=False):
            total += inverse(a.lat, a.lon, b.lat, b.lon)[0]
        return total


def describe() -> list[dict[str, float | str]]:
    """The three legs: planned distance and initial true bearing, beside the paper's figures."""
    out: list[dict[str, float | str]] = []
    for i, leg in enumerate(legs(CROSSING)):
        a, b = leg[0], leg[-1]
        _, az, _ = inverse(a.lat, a.lon, b.lat, b.lon)
        p = PAPER_LEGS[i]
        out.append(
            {
                "from": a.name,
                "to": b.name,
                "route_km": leg_distance_m(leg) / 1000.0,
                "port_to_port_km": inverse(a.lat, a.lon, b.lat, b.lon)[0] / 1000.0,
                "bearing_deg": az,
                "paper_km": float(p["distance_km"]),  # type: ignore[arg-type]
                "paper_angle_deg": float(p["angle_deg"]),  # type: ignore[arg-type]
                "paper_bearing_deg": paper_angle_to_bearing(float(p["angle_deg"])),  # type: ignore[arg-type]
            }
        )
    return out


def wrap180(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def bearing_to_math(bearing_deg: float) -> float:
    """True bearing -> the paper's angle (counter-clockwise from East), -180..180."""
    return wrap180(90.0 - bearing_deg)


__all__ = [
    "CROSSING",
    "PAPER_LEGS",
    "Navigator",
    "Order",
    "SpeedProfile",
    "Waypoint",
    "describe",
    "direct",
    "inverse",
    "legs",
    "paper_angle_to_bearing",
    "scaled",
    "wrap180",
    "bearing_to_math",
]
