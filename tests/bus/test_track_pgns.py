"""Track control on the wire (issue 19): NMEA 2000 129283 / 129284 / 129285 as `N2kNode` sends them, decoded
by two independent decoders (PyPI nmea2000, canboat 9 database; canboatjs, Signal K server's decoder, when
node and @canboat/canboatjs are found) to the same values; and the NMEA 0183 sentences a chart plotter sends
(APB, XTE, RMB, RTE, WPL): built from SI values, parsed strictly, read by pynmea2."""

from __future__ import annotations

import json
import math
import os
import subprocess

import pynmea2
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nmea2000 import NMEA2000Decoder

from bus import nmea0183 as n0183
from bus.logfiles import format_candump
from bus.n2k import pgns, units
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode
from tests.bus.test_canboatjs import MODULES, NODE, SCRIPT
from tests.bus.test_cross_nmea2000 import _compare

XTE = (129283, {"sid": 5, "xteMode": 0, "navigationTerminated": 0, "xte": -12.34})
NAV = (129284, {
    "sid": 5, "distanceToWaypoint": 15432.1, "courseBearingReference": 0, "perpendicularCrossed": 0,
    "arrivalCircleEntered": 1, "calculationType": 0, "etaTime": 45296.5, "etaDate": 20812,
    "bearingOriginToDestinationWaypoint": 0.8123, "bearingPositionToDestinationWaypoint": 0.8234,
    "originWaypointNumber": 1, "destinationWaypointNumber": 2,
    "destinationLatitude": 41.3851234, "destinationLongitude": 2.1734567, "waypointClosingVelocity": -7.45,
})
ROUTE_HEADER = {"startRps": 0, "databaseId": 0, "routeId": 3, "navigationDirectionInRoute": 0,
                "supplementaryRouteWpDataAvailable": 0}
ROUTE = [
    pgns.RouteWaypoint(0, "ORAN", 357123456, -6543210),
    pgns.RouteWaypoint(1, "WP001", 368000000, -1000000),
    pgns.RouteWaypoint(2, "BARCELONA", 413851000, 21734000),
]


def _node(new_bus, clock):
    tx, spy = new_bus(), new_bus()
    node = N2kNode(tx, make_name("plotter", 77), 42, clock=clock, heartbeat_interval=None)
    node.start()
    clock.advance(0.3)
    node.poll()
    assert node.claimed
    return node, spy


def _send_all(node):
    for pgn, si in (XTE, NAV):
        assert node.send_si(pgn, si)
    assert node.send_payload(129285, pgns.encode_route_wp(ROUTE_HEADER, "PAPER", ROUTE))


def test_rows_match_canboat_names_offsets_and_lookups():
    d = pgns.get(129283)
    assert (d.length, d.fast, d.priority) == (8, False, 3)
    assert d.field("xte").signed and d.field("xte").resolution == 0.01
    d = pgns.get(129284)
    assert (d.length, d.fast) == (34, True)
    assert d.field("waypointClosingVelocity").signed and not d.field("distanceToWaypoint").signed
    assert pgns.LOOKUPS["RESIDUAL_MODE"][0] == "Autonomous" and pgns.LOOKUPS["BEARING_MODE"][1] == "Rhumbline"
    assert pgns.get(129285).variable and 129285 in pgns.FAST_PACKET_PGNS


def test_route_wp_roundtrip_and_strings():
    p = pgns.encode_route_wp(ROUTE_HEADER, "PAPER", ROUTE)
    assert len(p) == pgns.route_wp_size("PAPER", [w.name for w in ROUTE])
    # the fixed part, then the name as STRING_LAU: length counting itself and the control byte, ASCII = 1
    assert p[9:16] == bytes((7, 1)) + b"PAPER" and p[16] == 0xFF
    info = pgns.decode_route_wp(p)
    assert info.route_name == "PAPER" and info.waypoints == tuple(ROUTE)
    assert info.header["nitems"] == 3 and info.header["routeId"] == 3
    uni = pgns.decode_route_wp(pgns.encode_route_wp({}, "Øresund", []))
    assert uni.route_name == "Øresund" and uni.waypoints == ()


@pytest.mark.parametrize("cut", [8, 10, 17, 20, 30, 53])
def test_route_wp_cut_short_is_a_decode_error(cut):
    p = pgns.encode_route_wp(ROUTE_HEADER, "PAPER", ROUTE)
    with pytest.raises(pgns.DecodeError):
        pgns.decode_route_wp(p[:cut])


def test_route_wp_encode_errors():
    with pytest.raises(pgns.EncodeError):
        pgns.encode_raw(129285, {"nitems": 0})  # the fixed part alone is no message
    with pytest.raises(pgns.EncodeError):
        pgns.encode_route_wp({"nitems": 2}, "R", ROUTE)
    with pytest.raises(pgns.EncodeError):
        pgns.encode_route_wp({}, "R", [pgns.RouteWaypoint(0, "A", 2**31, 0)])
    with pytest.raises(pgns.EncodeError):  # more than a fast packet holds
        pgns.encode_route_wp({}, "R", [pgns.RouteWaypoint(i, f"WAYPOINT{i:04d}", 0, 0) for i in range(12)])


def test_track_pgns_decode_the_same_in_nmea2000(new_bus, clock, drain):
    node, spy = _node(new_bus, clock)
    _send_all(node)
    dec = NMEA2000Decoder(units="si")
    got = [r for r in (dec.decode(format_candump(f, "vcan0")) for f in drain(spy)) if r is not None]
    data = [r for r in got if r.PGN in (129283, 129284, 129285)]
    assert [r.PGN for r in data] == [129283, 129284, 129285]
    for (pgn, si), r in zip((XTE, NAV), data[:2], strict=True):
        assert r.priority == 3 and r.source == 42
        ours = units.to_si(pgn, pgns.decode_raw(pgn, pgns.encode_raw(pgn, units.from_si(pgn, si))))
        _compare(ours, r, pgn)
        for k, v in si.items():
            if isinstance(v, float):
                assert ours[k] == pytest.approx(v, abs=pgns.get(pgn).field(k).resolution / 2 + 1e-9), k
    fields = {f.id: f for f in data[2].fields}
    assert fields["nitems"].value == 3 and fields["routeId"].value == 3
    assert fields["routeName"].value == "PAPER"
    items = fields["##list##"].value
    assert [it["wpName"].value for it in items] == [w.name for w in ROUTE]
    assert [it["wpId"].value for it in items] == [w.wp_id for w in ROUTE]
    for it, w in zip(items, ROUTE, strict=True):
        assert it["wpLatitude"].value == pytest.approx(w.latitude * 1e-7, abs=1e-9)
        assert it["wpLongitude"].value == pytest.approx(w.longitude * 1e-7, abs=1e-9)


@pytest.mark.skipif(not (NODE and MODULES), reason="node with @canboat/canboatjs not available")
def test_track_pgns_decode_the_same_in_canboatjs(new_bus, clock, drain):
    node, spy = _node(new_bus, clock)
    _send_all(node)
    lines = [format_candump(m, "vcan0") for m in drain(spy)]
    out = subprocess.run([NODE, str(SCRIPT)], input="\n".join(lines) + "\n", capture_output=True, text=True,
                         timeout=60, env={**os.environ, "NODE_PATH": str(MODULES)}, check=True)
    by_pgn = {g["pgn"]: g["fields"] for g in map(json.loads, out.stdout.splitlines()) if g and g["src"] == 42}
    x = by_pgn[129283]
    assert x["xte"] == pytest.approx(-12.34) and x["xteMode"] == "Autonomous"
    nav = by_pgn[129284]
    assert nav["distanceToWaypoint"] == pytest.approx(15432.1)
    assert nav["bearingPositionToDestinationWaypoint"] == pytest.approx(0.8234)
    assert nav["destinationLatitude"] == pytest.approx(41.3851234, abs=1e-7)
    assert nav["waypointClosingVelocity"] == pytest.approx(-7.45)
    assert nav["arrivalCircleEntered"] == "Yes" and nav["perpendicularCrossed"] == "No"
    r = by_pgn[129285]
    assert r["routeName"] == "PAPER" and r["nitems"] == 3
    assert [w["wpName"] for w in r["list"]] == [w.name for w in ROUTE]
    assert r["list"][2]["wpLongitude"] == pytest.approx(2.1734, abs=1e-7)


# --- NMEA 0183 ---------------------------------------------------------------------------------------------


def test_0183_builders_parse_strictly_and_in_pynmea2():
    a = n0183.apb(-40.0, arrived=False, perpendicular=True, bearing_origin_dest=math.radians(45.5),
                  dest_id="WP002", bearing_to_dest=math.radians(47.0), heading_to_steer=math.radians(46.0))
    assert a.startswith("$GPAPB,A,A,0.022,R,N,V,A,45.5,T,WP002,47.0,T,46.0,T,A*")
    p = pynmea2.parse(a)
    assert p.dir_steer == "R" and p.dest_waypoint_id == "WP002" and float(p.heading_to_dest) == 46.0
    si = n0183.to_si(n0183.parse_line(a))
    assert si["xte"] == pytest.approx(-40.0, abs=1.0) and si["valid"] and si["perpendicular"]
    assert si["heading_to_steer"] == pytest.approx(math.radians(46.0))

    x = n0183.xte(123.0)
    assert x.startswith("$GPXTE,A,A,0.066,L,N,A*")
    assert pynmea2.parse(x).correction_dir == "L"
    assert n0183.to_si(n0183.parse_line(x))["xte"] == pytest.approx(123.0, abs=1.0)
    bad = n0183.to_si(n0183.parse_line(n0183.xte(None)))
    assert not bad["valid"] and bad["xte"] is None

    r = n0183.rmb(40.0, origin_id="WP001", dest_id="WP002", dest_lat=41.3851, dest_lon=2.1734,
                  range_m=12000.0, bearing_to_dest=1.0, closing_velocity=7.5, arrived=False)
    p = pynmea2.parse(r)
    assert p.dest_waypoint_id == "WP002" and p.dest_lat_dir == "N" and p.arrival_alarm == "V"
    si = n0183.to_si(n0183.parse_line(r))
    assert si["dest_lat"] == pytest.approx(41.3851, abs=1e-6)
    assert si["dest_lon"] == pytest.approx(2.1734, abs=1e-6)
    assert si["range"] == pytest.approx(12000.0, abs=0.05 * n0183.NM)
    assert si["closing_velocity"] == pytest.approx(7.5, abs=0.05 * n0183.KNOT)

    w = n0183.wpl(-35.6995, -0.6417, "ORAN")
    p = pynmea2.parse(w)
    assert p.waypoint_id == "ORAN" and p.lat_dir == "S" and p.lon_dir == "W"
    si = n0183.to_si(n0183.parse_line(w))
    assert (si["lat"], si["lon"]) == (pytest.approx(-35.6995), pytest.approx(-0.6417))


def test_rte_splits_within_82_characters():
    ids = [f"WP{i:03d}" for i in range(25)]
    lines = n0183.rte("PAPER", ids)
    assert len(lines) > 1 and all(len(x) + 2 <= n0183.MAX_LENGTH for x in lines)
    got: list[str] = []
    for i, x in enumerate(lines):
        si = n0183.to_si(n0183.parse_line(x))
        assert (si["total"], si["number"], si["route_id"]) == (len(lines), i + 1, "PAPER")
        assert not si["working"]
        got += si["waypoints"]
        assert pynmea2.parse(x).active_route_id == "PAPER"
    assert got == ids


@pytest.mark.parametrize("line", [
    "$GPXTE,A,A,0.066,X,N,A",  # direction not L/R
    "$GPXTE,A,A,-0.066,L,N,A",  # a negative magnitude
    "$GPXTE,A,A,0.066,L",  # too few fields
    "$GPAPB,A,A,0.022,R,N,V,A,400.0,T,WP002,47.0,T,46.0,T,A",  # bearing beyond 360
    "$GPAPB,A,A,0.022,R,N,V,A,45.5,Q,WP002,47.0,T,46.0,T,A",  # reference not M/T
    "$GPRMB,A,0.022,L,WP001,WP002,4163.1060,N,00210.4040,E,6.5,57.3,14.6,V,A",  # 63 minutes
    "$GPRMB,A,0.022,L,WP001,WP002,4123.1060,X,00210.4040,E,6.5,57.3,14.6,V,A",  # hemisphere
    "$GPRTE,1,1,x,PAPER,WP001",  # mode not c/w
    "$GPWPL,9123.0000,N,00038.5020,W,ORAN",  # latitude beyond 90
    "$GPWPL,3541.9700,S,00038.5020,W",  # no id
])
def test_0183_strict_parser_refuses(line):
    body = line[1:]
    with pytest.raises(n0183.NmeaError) as exc:
        n0183.parse_line(f"{line}*{n0183.checksum(body):02X}")
    assert exc.value.reason in ("out_of_range", "bad_field", "truncated")


def test_0183_builders_refuse_reserved_characters_in_ids():
    with pytest.raises(ValueError):
        n0183.wpl(0.0, 0.0, "A,B")
    with pytest.raises(ValueError):
        n0183.rte("R*1", ["A"])


@settings(max_examples=80, deadline=None)
@given(xte_m=st.floats(-18000.0, 18000.0), brg=st.floats(0.0, 6.28318))
def test_0183_xte_sign_and_magnitude_roundtrip(xte_m, brg):
    a = n0183.apb(xte_m, arrived=False, perpendicular=False, bearing_origin_dest=brg, dest_id="D",
                  bearing_to_dest=brg, heading_to_steer=brg)
    si = n0183.to_si(n0183.parse_line(a))
    assert si["xte"] == pytest.approx(xte_m, abs=0.0005 * n0183.NM + 1e-9)
    if abs(xte_m) > 1.0:
        assert math.copysign(1.0, si["xte"]) == math.copysign(1.0, xte_m)
    assert abs(math.remainder(si["bearing_origin_dest"] - brg, 2 * math.pi)) <= math.radians(0.05) + 1e-9


def test_sniff_shows_the_route(new_bus, clock, drain):
    from bus.sniff import N2kDecoder

    node, spy = _node(new_bus, clock)
    _send_all(node)
    dec = N2kDecoder()
    got = [d for d in (dec.decode(f) for f in drain(spy)) if d is not None and d.pgn == 129285]
    assert len(got) == 1
    f = got[0].fields
    assert f["routeName"] == "PAPER" and f["nitems"] == 3
    assert [w["wpName"] for w in f["list"]] == ["ORAN", "WP001", "BARCELONA"]
    assert f["list"][2]["wpLatitude"] == pytest.approx(41.3851)
