"""The chart plotter (bus/devices/plotter.py): its geodesy, what it sends at which rates over either wiring,
the fix it takes, the waypoint advance, the route on request, a lost fix."""

from __future__ import annotations

import itertools
import math

import pytest
from geographiclib.geodesic import Geodesic
from nmea2000 import NMEA2000Decoder

from bus import nmea0183
from bus.devices.plotter import ChartPlotter, RoutePoint, track_fix
from bus.n2k import pgns, units
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode
from bus.transports.nmea_ports import open_line_port

G = Geodesic.WGS84
A = (36.0, 0.0)
ROUTE = [RoutePoint("Start", *A), RoutePoint("Mid", 36.5, 0.3), RoutePoint("End", 36.5, 1.0)]
_ports = itertools.count()


@pytest.mark.parametrize(("s", "off"), [(1000.0, 50.0), (30000.0, -400.0), (-2000.0, 10.0), (70000.0, 5.0)])
def test_track_fix_along_and_cross_track(s, off):
    b = ROUTE[1]
    line = G.InverseLine(A[0], A[1], b.lat, b.lon)
    p = line.Position(s)
    q = G.Direct(p["lat2"], p["lon2"], p["azi2"] + 90.0, off)  # to starboard of the track when off > 0
    tf = track_fix(A[0], A[1], b.lat, b.lon, q["lat2"], q["lon2"])
    assert tf.along == pytest.approx(s, abs=0.01)
    assert tf.xte == pytest.approx(off, abs=0.01)
    assert math.degrees(tf.azimuth) == pytest.approx(p["azi2"] % 360.0, abs=1e-3)
    assert tf.length == pytest.approx(line.s13)


class Rig:
    """A plotter and a GNSS node on one virtual bus, a listener, a clock of 0.1 s ticks."""

    def __init__(self, new_bus, clock, via="n2k", route=ROUTE, **kw):
        self.clock = clock
        self.port = self.peer = None
        if via != "n2k":
            name = f"local:plotter-test-{next(_ports)}"
            self.port, self.peer = open_line_port(name), open_line_port(name)
        self.plotter = ChartPlotter(new_bus(), clock, route, port=self.port, via=via, **kw)
        self.gnss = N2kNode(new_bus(), make_name("gnss", 5), 13, clock=clock, heartbeat_interval=None)
        self.spy = new_bus()
        self.plotter.start()
        self.gnss.start()
        self.frames = []
        self.lines = []
        self.step(0.4)

    def fix(self, lat, lon, cog=None, sog=None, method=1):
        self.gnss.send_si(129029, {"sid": 1, "latitude": lat, "longitude": lon, "method": method,
                                    "gnssType": 0, "integrity": 0, "numberOfSvs": 9, "referenceStations": 0})
        self.gnss.send_si(129025, {"latitude": lat if method else None, "longitude": lon if method else None})
        if cog is not None:
            self.gnss.send_si(129026, {"sid": 1, "cogReference": 0, "cog": cog, "sog": sog})

    def step(self, seconds, fix=None):
        for _ in range(round(seconds / 0.1)):
            self.clock.advance(0.1)
            self.gnss.poll()
            if fix is not None and abs((self.clock.t + 1e-6) % 1.0) < 0.05:
                self.fix(*fix)
            self.plotter.tick()
            m = self.spy.recv(0)
            while m is not None:
                self.frames.append(m)
                m = self.spy.recv(0)
            if self.peer is not None:
                self.lines += self.peer.read_lines()

    def decoded(self):
        dec = NMEA2000Decoder(units="si")
        out = [dec.decode(f) for f in self.frames]
        return [r for r in out if r is not None and r.source == self.plotter.node.address]


def _offset(lat_a, lon_a, lat_b, lon_b, s, off):
    line = G.InverseLine(lat_a, lon_a, lat_b, lon_b)
    p = line.Position(s)
    q = G.Direct(p["lat2"], p["lon2"], p["azi2"] + 90.0, off)
    return q["lat2"], q["lon2"]


def test_n2k_rates_values_and_route(new_bus, clock):
    rig = Rig(new_bus, clock)
    lat, lon = _offset(*A, ROUTE[1].lat, ROUTE[1].lon, 5000.0, -120.0)  # 120 m to port of the track
    rig.step(10.0, fix=(lat, lon, math.radians(25.0), 7.0))
    got = rig.decoded()
    xte = [r for r in got if r.PGN == 129283]
    nav = [r for r in got if r.PGN == 129284]
    route = [r for r in got if r.PGN == 129285]
    assert 9 <= len(xte) <= 11 and 9 <= len(nav) <= 11  # 1 Hz
    assert len(route) == 1  # at start; on change and request only
    last = {f.id: f.value for f in xte[-1].fields}
    assert last["xte"] == pytest.approx(-120.0, abs=0.02)  # to port: steer to starboard
    assert last["navigationTerminated"] == "No"
    n = {f.id: f for f in nav[-1].fields}
    dist, az, _ = (lambda g: (g["s12"], g["azi1"], None))(G.Inverse(lat, lon, ROUTE[1].lat, ROUTE[1].lon))
    assert n["distanceToWaypoint"].value == pytest.approx(dist, abs=0.01)
    assert math.degrees(n["bearingPositionToDestinationWaypoint"].value) == pytest.approx(az % 360, abs=0.01)
    assert n["destinationWaypointNumber"].value == 1 and n["originWaypointNumber"].value == 0
    assert n["waypointClosingVelocity"].value == pytest.approx(
        7.0 * math.cos(math.radians(25.0 - az)), abs=0.01)
    assert n["destinationLatitude"].value == pytest.approx(36.5, abs=1e-7)
    items = {f.id: f.value for f in route[0].fields}["##list##"]
    assert [it["wpName"].value for it in items] == ["Start", "Mid", "End"]
    assert rig.plotter.nav["valid"] and rig.plotter.nav["leg"] == 1


def test_route_on_iso_request_and_split_over_messages(new_bus, clock):
    long_route = [RoutePoint(f"Waypoint number {i:02d}", 36.0 + 0.01 * i, 0.01 * i) for i in range(20)]
    rig = Rig(new_bus, clock, route=long_route)
    msgs = rig.plotter.route_messages()
    assert len(msgs) > 1 and all(len(m) <= 223 for m in msgs)
    infos = [pgns.decode_route_wp(m) for m in msgs]
    assert [w.name for i in infos for w in i.waypoints] == [w.name for w in long_route]
    assert [i.header["startRps"] for i in infos] == list(
        itertools.accumulate([0] + [len(i.waypoints) for i in infos[:-1]]))
    asker = N2kNode(new_bus(), make_name("panel", 9), 60, clock=clock, heartbeat_interval=None)
    asker.start()
    rig.step(0.4)
    asker.poll()
    before = len([r for r in rig.decoded() if r.PGN == 129285])
    assert asker.request(129285, dst=rig.plotter.node.address)
    rig.step(0.2)
    after = [r for r in rig.decoded() if r.PGN == 129285]
    assert len(after) - before == len(msgs)
    assert not [r for r in rig.decoded() if r.PGN == 59392]  # answered, not NAKed


def test_waypoint_advance_circle_perpendicular_and_end(new_bus, clock):
    rig = Rig(new_bus, clock, arrival_m=500.0)
    b = ROUTE[1]
    d = G.Inverse(*A, b.lat, b.lon)["s12"]
    # 300 m before Mid, 200 m off the track: inside the circle -> leg 2
    rig.step(2.0, fix=(*_offset(*A, b.lat, b.lon, d - 300.0, 200.0), 0.5, 7.0))
    assert rig.plotter.leg == 2 and rig.plotter.advances[0]["why"] == "arrival circle"
    c = ROUTE[2]
    d2 = G.Inverse(b.lat, b.lon, c.lat, c.lon)["s12"]
    # past End's perpendicular, 2 km off: the end of the route
    rig.step(2.0, fix=(*_offset(b.lat, b.lon, c.lat, c.lon, d2 + 100.0, 2000.0), 1.5, 7.0))
    assert rig.plotter.terminated and rig.plotter.nav["perpendicular"]
    assert rig.plotter.leg == 2 and rig.plotter.advances[-1]["why"] == "end of route"
    got = rig.decoded()
    assert len([r for r in got if r.PGN == 129285]) == 2  # at start and at the advance
    last = {f.id: f.value for f in [r for r in got if r.PGN == 129283][-1].fields}
    assert last["navigationTerminated"] == "Yes"


def test_perpendicular_advance_without_the_circle(new_bus, clock):
    rig = Rig(new_bus, clock, arrival_m=100.0)
    b = ROUTE[1]
    d = G.Inverse(*A, b.lat, b.lon)["s12"]
    rig.step(2.0, fix=(*_offset(*A, b.lat, b.lon, d + 10.0, 800.0), 0.5, 7.0))
    assert rig.plotter.leg == 2 and rig.plotter.advances[0]["why"] == "perpendicular"


def test_fix_lost_sends_not_available(new_bus, clock):
    rig = Rig(new_bus, clock)
    rig.step(3.0, fix=(36.1, 0.05, 0.5, 7.0))
    assert rig.plotter.nav["valid"]
    rig.step(5.0, fix=(36.1, 0.05, 0.5, 7.0, 0))  # method 0: no fix
    assert not rig.plotter.nav["valid"] and rig.plotter.fixes_lost >= 4
    last = {f.id: f.value for f in [r for r in rig.decoded() if r.PGN == 129283][-1].fields}
    assert last["xte"] is None
    nav = {f.id: f.value for f in [r for r in rig.decoded() if r.PGN == 129284][-1].fields}
    assert nav["distanceToWaypoint"] is None and nav["destinationWaypointNumber"] == 1
    rig.step(2.0, fix=(36.1, 0.05, 0.5, 7.0))
    assert rig.plotter.nav["valid"]


def test_n0183_sentences_and_rates(new_bus, clock):
    rig = Rig(new_bus, clock, via="n0183")
    lat, lon = _offset(*A, ROUTE[1].lat, ROUTE[1].lon, 5000.0, 300.0)
    rig.step(10.0, fix=(lat, lon, math.radians(25.0), 7.0))
    kinds = [nmea0183.parse_line(x).sentence_type for x in rig.lines]
    assert 9 <= kinds.count("APB") <= 11 and kinds.count("APB") == kinds.count("XTE") == kinds.count("RMB")
    # every 5 s (at 0.1, 5.1, 10.1 s of 10.4 s): the route from the origin
    assert kinds.count("RTE") == 3 and kinds.count("WPL") == 9
    apb = [nmea0183.to_si(nmea0183.parse_line(x)) for x in rig.lines if "APB" in x][-1]
    assert apb["valid"] and apb["xte"] == pytest.approx(300.0, abs=0.6 * nmea0183.NM / 1000)
    assert apb["dest_id"] == "WP001"
    rmb = [nmea0183.to_si(nmea0183.parse_line(x)) for x in rig.lines if "RMB" in x][-1]
    assert rmb["dest_lat"] == pytest.approx(36.5, abs=1e-6) and rmb["origin_id"] == "WP000"
    rte = [nmea0183.to_si(nmea0183.parse_line(x)) for x in rig.lines if "RTE" in x][-1]
    assert rte["working"] and rte["waypoints"] == ["WP000", "WP001", "WP002"]
    assert not [r for r in rig.decoded() if r.PGN in (129283, 129284, 129285)]  # this wiring: 0183 only


def test_fix_from_an_nmea0183_gnss(new_bus, clock):
    name = f"local:plotter-fix-{next(_ports)}"
    gps, inp = open_line_port(name), open_line_port(name)
    rig = Rig(new_bus, clock, fix_port=inp)
    lat, lon = _offset(*A, ROUTE[1].lat, ROUTE[1].lon, 2000.0, 40.0)
    for _ in range(3):
        gps.write_line(nmea0183.gga(clock.t, lat, lon))
        gps.write_line(nmea0183.rmc(clock.t, lat, lon, 7.0, 0.5, (2026, 12, 25)))
        rig.step(1.0)
    assert rig.plotter.nav["valid"]
    # GGA/RMC carry 1e-4 minutes (0.19 m)
    assert rig.plotter.nav["xte"] == pytest.approx(40.0, abs=0.5)
    assert rig.plotter.sog == pytest.approx(7.0, abs=0.01)


def test_bad_construction():
    with pytest.raises(ValueError):
        ChartPlotter(None, lambda: 0.0, ROUTE[:1])  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        ChartPlotter(None, lambda: 0.0, ROUTE, via="n0183")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        ChartPlotter(None, lambda: 0.0, [RoutePoint("x", 91.0, 0.0), *ROUTE])  # type: ignore[arg-type]
    assert units.to_si(129283, pgns.decode_raw(129283, pgns.encode_raw(129283, {"xte": -5})))["xte"] == -0.05
