"""The next leg's bearing from the route (firmware/hal/route.py, C: firmware/c/app/ap_route.c): integers only,
the same bit for bit in Python and C, within the output's rounding of the WGS-84 geodesic for legs of
0.1-500 km; the route table's capacity and drops in the HAL."""

from __future__ import annotations

import ctypes
import math
import random
from pathlib import Path

import pytest
from geographiclib.geodesic import Geodesic

from bus.n2k.pgns import RouteWaypoint, encode_route_wp
from firmware.hal import c_node, route
from firmware.hal.inputs import InputLatch
from firmware.hal.n2k_in import N2kInput

WGS84 = Geodesic.WGS84


def sphere_bearing(lat1: float, lon1: float, lat2: float, lon2: float) -> int:
    """The HAL's bearing before (wire.bearing_deg_to_raw, removed): a sphere's great circle, in doubles."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dl = math.radians(lon2 - lon1)
    y = math.sin(dl) * math.cos(p2)
    x = math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl)
    return round((math.atan2(y, x) % (2.0 * math.pi)) * 1e4) % 62832


def _err(raw: int, ref_rad: float) -> float:
    return abs((raw * 1e-4 - ref_rad + math.pi) % (2.0 * math.pi) - math.pi)


def legs(n: int, seed: int, lat_max: float = 85.0, d_min: float = 100.0,
         d_max: float = 500_000.0) -> list[tuple[int, int, int, int]]:
    """Random legs (1e-7 deg) of d_min..d_max m (log-uniform) from points within +-lat_max."""
    r = random.Random(seed)
    out = []
    while len(out) < n:
        lat, lon = r.uniform(-lat_max, lat_max), r.uniform(-180.0, 180.0)
        d = math.exp(r.uniform(math.log(d_min), math.log(d_max)))
        g = WGS84.Direct(lat, lon, r.uniform(0.0, 360.0), d)
        if abs(g["lat2"]) > lat_max:
            continue
        out.append((round(lat * 1e7), round(lon * 1e7), round(g["lat2"] * 1e7), round(g["lon2"] * 1e7)))
    return out


def test_bearing_is_the_great_circle_before_and_the_geodesic_with_the_ellipsoid() -> None:
    """Legs of 0.1-500 km between 85 deg S and N. The default (the sphere): the bearing the HAL had in
    doubles, equal on all but a few rounding ties (1 unit), 34e-4 rad at most from geographiclib's WGS-84
    azimuth (the ellipsoid's flattening), as before. `ellipsoid=True`: within 0.53e-4 rad of the geodesic
    (the output's rounding is 0.5e-4)."""
    worst_e = worst_s = 0.0
    same = 0
    cases = legs(3000, 1)
    for la1, lo1, la2, lo2 in cases:
        ref = math.radians(WGS84.Inverse(la1 * 1e-7, lo1 * 1e-7, la2 * 1e-7, lo2 * 1e-7)["azi1"])
        s = route.leg_bearing(la1, lo1, la2, lo2)
        e = route.leg_bearing(la1, lo1, la2, lo2, ellipsoid=True)
        assert s is not None and e is not None and 0 <= s <= 62831 and 0 <= e <= 62831
        old = sphere_bearing(la1 * 1e-7, lo1 * 1e-7, la2 * 1e-7, lo2 * 1e-7)
        assert min(abs(s - old), 62832 - abs(s - old)) <= 1
        same += s == old
        worst_s = max(worst_s, _err(s, ref))
        worst_e = max(worst_e, _err(e, ref))
    assert same >= len(cases) - 10
    assert worst_e <= 0.53e-4, worst_e
    assert 20e-4 < worst_s <= 34.5e-4, worst_s


def test_bearing_edges() -> None:
    b = route.leg_bearing
    assert b(0, 0, 0, 0) is None and b(0, 1_800_000_000, 0, -1_800_000_000) is None  # the same point
    assert b(0, 0, 10_000, 0) == 0 and b(0, 0, 0, 10_000) == 15708  # north, east
    assert b(0, 0, -10_000, 0) == 31416 and b(0, 0, 0, -10_000) == 47124  # south, west
    assert b(0, 1_799_999_000, 0, -1_799_999_000) == 15708  # east across the antimeridian
    assert b(0, -1_799_999_000, 0, 1_799_999_000) == 47124
    for args in [(900_000_000, 0, -900_000_000, 1_800_000_000), (-900_000_000, 5, 900_000_000, -5),
                 (899_999_999, -1_800_000_000, 900_000_000, 1_800_000_000), (0, 0, 1, 0), (0, 0, 0, 1)]:
        raw = b(*args)
        assert raw is None or 0 <= raw <= 62831


@pytest.fixture(scope="module")
def lib() -> ctypes.CDLL:
    try:
        path: Path = c_node.build()
    except (OSError, RuntimeError) as exc:  # no C compiler
        pytest.skip(f"C node does not build: {exc}")
    dll = ctypes.CDLL(str(path))
    dll.ap_route_bearing.argtypes = [ctypes.c_int32] * 4 + [ctypes.POINTER(ctypes.c_uint16)]
    dll.ap_route_bearing.restype = ctypes.c_int
    return dll


def test_c_bearing_is_the_python_bearing_bit_for_bit(lib: ctypes.CDLL) -> None:
    """ap_route_bearing (C) against route.leg_bearing (Python): random legs over the whole domain (any two
    positions, the poles, the antimeridian) and short ones; every result equal, None where C says 0."""
    r = random.Random(7)
    cases = [(a, b, c, d) for a, b, c, d in legs(2000, 3, lat_max=90.0, d_min=1.0, d_max=2_000_000.0)]
    for _ in range(20000):
        cases.append((r.randint(-900_000_000, 900_000_000), r.randint(-1_800_000_000, 1_800_000_000),
                      r.randint(-900_000_000, 900_000_000), r.randint(-1_800_000_000, 1_800_000_000)))
        la, lo = r.randint(-900_000_000, 900_000_000), r.randint(-1_800_000_000, 1_800_000_000)
        s = r.choice([1, 3, 100, 10_000, 1_000_000])
        cases.append((la, lo, max(-900_000_000, min(900_000_000, la + r.randint(-s, s))),
                      max(-1_800_000_000, min(1_800_000_000, lo + r.randint(-s, s)))))
    edge = [-900_000_000, -1, 0, 1, 900_000_000]
    edge_lon = [-1_800_000_000, -1, 0, 1, 1_800_000_000]
    cases += [(a, b, c, d) for a in edge for b in edge_lon for c in edge for d in edge_lon]
    out = ctypes.c_uint16()
    for a, b, c, d in cases:
        ok = lib.ap_route_bearing(a, b, c, d, ctypes.byref(out))
        assert (out.value if ok else None) == route.leg_bearing(a, b, c, d), (a, b, c, d)


def test_route_table_capacity_and_the_hal_drops() -> None:
    """The HAL keeps at most ROUTE_MAX waypoints: a new one beyond is dropped (route.full), a known one is
    still moved; n/a and out-of-range positions are dropped; a payload that does not decode changes
    nothing."""
    latch = InputLatch()
    d = N2kInput(latch, None, None, heading=True, speed=True)  # type: ignore[arg-type]
    hdr = {"startRps": 0, "databaseId": 0, "routeId": 1}
    wps = [RouteWaypoint(i, "", 100_000 * i, 0) for i in range(15)]
    d.feed(129285, 30, encode_route_wp(hdr, "R", wps))
    more = [RouteWaypoint(i, "", 100_000 * i, 5) for i in range(10, 40)]
    d.feed(129285, 30, encode_route_wp(dict(hdr, startRps=15), "R", more[:15]))  # 10..14 known, 15..24 new
    d.feed(129285, 30, encode_route_wp(dict(hdr, startRps=25), "R", more[15:]))  # 25..31 stored, 32..39 not
    assert len(d.route) == route.ROUTE_MAX and set(d.route) == set(range(32))
    assert latch.drops["route.full"] == 8
    assert d.route.points[12] == (1_200_000, 5)  # known ids moved
    bad = [RouteWaypoint(3, "", 900_000_001, 0), RouteWaypoint(4, "", 0, -1_800_000_001)]
    d.feed(129285, 30, encode_route_wp(dict(hdr, startRps=50), "R", bad))
    assert latch.drops["route.range"] == 2 and d.route.points[3] == (300_000, 0)
    good = encode_route_wp(hdr, "R", wps[:3])
    d.feed(129285, 30, good[:-3])  # cut short: undecodable, the table as it was
    assert latch.drops["n2k.undecodable"] == 1 and len(d.route) == 32
    assert d.route.next_leg(0) == 0 and d.route.next_leg(30) == 0 and d.route.next_leg(31) is None
    assert d.route.next_leg(0xFFFFFFFF) is None
    d.feed(129285, 30, good)  # Start RPS# 0: a new route
    assert set(d.route) == {0, 1, 2} and latch.accepted["route"] == 5
