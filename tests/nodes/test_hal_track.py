"""Issue 19's track inputs in the HAL: 129283 / 129284 / 129285 and XTE / APB / RMB decoded into the core's
NAV inputs with the HAL's validation (n/a, error, magnetic, stale SID, bad status: dropped and counted);
127237 steering mode 5 (Track Control) is the NAV command; the status shows NAV as Track Control."""

from __future__ import annotations

import math

from test_nodes_hal import drv, n2k

from bus import nmea0183
from bus.n2k.pgns import RouteWaypoint, decode_raw, encode_raw, encode_route_wp
from firmware.core import io as core_io
from firmware.hal import outputs, wire
from firmware.node import Codes

DEG = math.pi / 180.0


def test_129283_xte_sign_and_sentinels() -> None:
    latch, d = n2k()
    d.feed(129283, 40, encode_raw(129283, {"sid": 1, "xteMode": 0, "navigationTerminated": 0, "xte": 2500}))
    assert latch.xte == 2500 and latch.xte_fresh == 1
    d.feed(129283, 40, encode_raw(129283, {"sid": 1, "navigationTerminated": 0, "xte": 100}))  # same SID
    d.feed(129283, 40, encode_raw(129283, {"sid": 2, "navigationTerminated": 1, "xte": 100}))
    d.feed(129283, 40, encode_raw(129283, {"sid": 3, "navigationTerminated": 0}))  # xte n/a
    assert latch.xte == 2500
    assert latch.drops == {"xte.stale": 1, "xte.terminated": 1, "xte.na": 1}


def _nav(sid: int, **kw: int) -> bytes:
    f = {"sid": sid, "distanceToWaypoint": 250000, "courseBearingReference": 0, "perpendicularCrossed": 0,
         "arrivalCircleEntered": 0, "bearingOriginToDestinationWaypoint": 15708,
         "bearingPositionToDestinationWaypoint": 15000, "originWaypointNumber": 0,
         "destinationWaypointNumber": 1}
    f.update(kw)
    return encode_raw(129284, f)


def test_129284_navigation_data_and_the_next_leg_from_129285() -> None:
    latch, d = n2k()
    d.feed(129284, 40, _nav(1))
    assert (latch.btk, latch.bwp, latch.dwp, latch.bnx_ok, latch.nav_fresh) == (15708, 15000, 250000, 0, 1)
    wps = [RouteWaypoint(0, "WP000", 0, 0), RouteWaypoint(1, "WP001", 0, 10_000_000),
           RouteWaypoint(2, "WP002", 10_000_000, 10_000_000)]  # east, then north
    d.feed(129285, 40, encode_route_wp({"startRps": 0, "nitems": 3, "databaseId": 0, "routeId": 1}, "R", wps))
    d.feed(129284, 40, _nav(2, arrivalCircleEntered=1))
    assert latch.bnx_ok == 1 and min(latch.bnx, 62832 - latch.bnx) < 20  # north
    assert latch.arrival == core_io.NAV_ARRIVAL
    d.feed(129284, 40, _nav(3, courseBearingReference=1))  # magnetic
    d.feed(129284, 40, _nav(4, bearingOriginToDestinationWaypoint=0xFFFF))
    assert latch.drops == {"nav.reference": 1, "nav.na": 1}


def test_127237_track_control_is_nav_and_the_status_says_so() -> None:
    latch, d = n2k()
    d.feed(127237, 30, encode_raw(127237, {"steeringMode": 5}))
    assert list(latch.commands) == [(Codes.NAV, 0)]

    class Out:
        mode = core_io.MODE_NAV
        rudder_order_valid = 1
        rudder_order = 100
        rudder_limit_exceeded = off_heading_exceeded = 0
        turn_mode = 1
        heading_to_steer = 1000
        rudder_limit = 3491
        off_heading_limit = 1745
        radius = 2000
        rot_preset = 167552
        alarms = alarms_unacked = 0

    f = decode_raw(127237, outputs.htc_status_payload(Out(), 1000, True))
    assert f["steeringMode"] == 5 and f["headingToSteerCourse"] == 1000


def test_0183_xte_apb_rmb() -> None:
    latch, d = drv()
    d.feed(nmea0183.xte(0.013 * 1852.0), "local:plotter")  # 0.013 NM to starboard of the track: steer L
    assert latch.xte == wire.dist_from_nm(0.013) and latch.xte_fresh == 1
    d.feed(nmea0183.apb(-0.016 * 1852.0, arrived=False, perpendicular=True, bearing_origin_dest=90 * DEG,
                        dest_id="WP1", bearing_to_dest=85 * DEG, heading_to_steer=85 * DEG), "local:plotter")
    assert latch.nav_fresh == 0  # APB has no range: the navigation data wait for RMB
    d.feed(nmea0183.rmb(-0.016 * 1852.0, origin_id="WP0", dest_id="WP1", dest_lat=0.0, dest_lon=1.0,
                        range_m=1852.0, bearing_to_dest=85 * DEG, closing_velocity=5.0, arrived=False),
           "local:plotter")
    assert latch.xte == -wire.dist_from_nm(0.016) and latch.nav_fresh == 1
    assert latch.btk == wire.heading_from_deg(90.0) and latch.bwp == wire.heading_from_deg(85.0)
    assert latch.dwp == 185200 and latch.arrival == core_io.NAV_PERPENDICULAR


def test_0183_rmb_alone_gives_the_track_from_xte_and_range() -> None:
    latch, d = drv()
    d.feed(nmea0183.rmb(0.054 * 1852.0, origin_id="WP0", dest_id="WP1", dest_lat=0.0, dest_lon=1.0,
                        range_m=0.5 * 1852.0,
                        bearing_to_dest=0.0, closing_velocity=5.0, arrived=False), "local:plotter")
    # right of a northbound... track at bearing asin(100 / 1000) to the right of the bearing to the waypoint
    want = math.degrees(math.asin(0.054 / 0.5))
    got = latch.btk * 1e-4 * 180.0 / math.pi
    assert abs(got - want) < 0.05 and latch.nav_fresh == 1
    d.feed(nmea0183.xte(10.0, valid=False), "local:plotter")
    assert latch.drops == {"xte.status": 1}


def test_129285_is_read_from_its_payload_when_the_node_passes_a_raw_record() -> None:
    """The node hands the HAL each message's raw record (N2kMessage.raw): for 129285 that record has only the
    fixed fields, the waypoints are in the payload (a stand run had no next leg, hence no wheel-over)."""
    latch, d = n2k()
    wps = [RouteWaypoint(0, "A", 0, 0), RouteWaypoint(1, "B", 0, 10_000_000),
           RouteWaypoint(2, "C", 10_000_000, 10_000_000)]
    payload = encode_route_wp({"startRps": 0, "nitems": 3, "databaseId": 0, "routeId": 1}, "R", wps)
    d.feed(129285, 40, payload, {"startRps": 0, "nitems": 3, "databaseId": 0, "routeId": 1})
    nav = _nav(1)
    d.feed(129284, 40, nav, decode_raw(129284, nav))
    assert latch.bnx_ok == 1 and set(d.route) == {0, 1, 2}
