"""The voyage: geodesy, the paper's angle convention, the navigator and the speed profile."""

from __future__ import annotations

import pytest

from stand import route
from stand.route import CROSSING, Navigator, SpeedProfile, direct, inverse, legs, paper_angle_to_bearing


def test_paper_angles_are_ccw_from_east():
    # route.md section 3: 90 - true initial bearing agrees with the paper within 1 deg
    for d in route.describe():
        assert abs(route.wrap180(d["paper_bearing_deg"] - d["bearing_deg"])) < 1.0
    assert paper_angle_to_bearing(70.4) == pytest.approx(19.6)
    assert paper_angle_to_bearing(-86.1) == pytest.approx(176.1)
    assert route.bearing_to_math(177.0) == pytest.approx(-87.0)


def test_three_legs_port_to_port():
    ls = legs(CROSSING)
    assert [(lg[0].name, lg[-1].name) for lg in ls] == [
        ("Oran", "Barcelona"),
        ("Barcelona", "La Spezia"),
        ("La Spezia", "Tunis"),
    ]
    km = [route.leg_distance_m(lg) / 1000 for lg in ls]
    # route.md: 672.6 km straight; 710.3 km via the gulf mouth; 822.6 km via the section-6.1 waypoints
    assert km[0] == pytest.approx(678.6, abs=1)  # via the harbour entrances
    assert km[1] == pytest.approx(710.3, abs=1)
    assert km[2] == pytest.approx(822.6, abs=1)
    d = route.describe()
    assert d[0]["bearing_deg"] == pytest.approx(20.5, abs=0.1)
    assert d[2]["port_to_port_km"] == pytest.approx(809.5, abs=0.5)


def test_route_stays_off_land():
    # sample every open-water segment every 2 km, away from the harbour approaches (5 km from a port)
    import numpy as np
    from global_land_mask import globe

    ports = [w for w in CROSSING if w.port]
    pts = []
    for a, b in zip(CROSSING, CROSSING[1:], strict=False):
        dist, az, _ = inverse(a.lat, a.lon, b.lat, b.lon)
        for s in np.arange(0.0, dist, 2000.0):
            lat, lon = direct(a.lat, a.lon, az, float(s))
            if all(abs(lat - p.lat) + abs(lon - p.lon) > 0.1 for p in ports):
                pts.append((lat, lon, a.name, b.name))
    assert len(pts) > 1000
    land = globe.is_land(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    assert not land.any(), [p for p, x in zip(pts, land, strict=True) if x][:5]


def test_speed_profile_uses_all_four_bands():
    prof = SpeedProfile(u_nom=7.0)
    bands = set()
    for leg, length in enumerate(route.Navigator(list(CROSSING)).leg_lengths_m):
        for k in range(200):
            f = prof.fraction(leg, length * k / 200, length)
            bands.add(1 if f <= 0.5 else 2 if f <= 0.8 else 3 if f <= 1.2 else 4)
    assert bands == {1, 2, 3, 4}


def _sail(nav: Navigator, speed: float = 7.0, dt: float = 10.0, max_steps: int = 200000):
    """A kinematic ship that turns instantly to each heading order."""
    lat, lon = nav.waypoints[0].lat, nav.waypoints[0].lon
    heading = None
    orders = []
    t = 0.0
    for _ in range(max_steps):
        o = nav.update(t, lat, lon)
        if o is not None:
            orders.append((t, o))
            if o.heading_deg is not None:
                heading = o.heading_deg
        if nav.done:
            break
        lat, lon = direct(lat, lon, heading, speed * dt)
        t += dt
    return orders, t


def test_navigator_sails_a_scaled_crossing_and_records_legs():
    wps = route.scaled(CROSSING, 0.02)
    nav = Navigator(wps, arrival_radius_m=300.0, profile=SpeedProfile(u_nom=7.0))
    orders, t = _sail(nav, dt=2.0)
    assert nav.done
    assert [(lg.start, lg.end) for lg in nav.legs] == [
        ("Oran", "Barcelona"),
        ("Barcelona", "La Spezia"),
        ("La Spezia", "Tunis"),
    ]
    assert all(lg.t_end is not None and lg.t_end > lg.t_start for lg in nav.legs)
    headings = [o.heading_deg for _, o in orders if o.heading_deg is not None]
    assert headings[0] == pytest.approx(20.5, abs=1.5)
    assert any(abs(h - 177) < 10 for h in headings)
    assert orders[-1][1].speed_m_s == 0.0


def test_navigator_whole_voyage_kinematic():
    nav = Navigator(list(CROSSING), arrival_radius_m=2000.0)
    orders, t = _sail(nav, speed=10.0, dt=30.0)
    assert nav.done
    total_km = sum(route.leg_distance_m(lg) for lg in legs(CROSSING)) / 1000
    assert t * 10.0 / 1000 == pytest.approx(total_km, rel=0.02)


def test_one_leg_and_its_speed_band():
    leg2 = route.one_leg(CROSSING, 2)
    assert (leg2[0].name, leg2[-1].name) == ("Barcelona", "La Spezia")
    nav = Navigator(leg2, profile=SpeedProfile(u_nom=7.0), leg_offset=1)
    order = nav.update(0.0, leg2[0].lat, leg2[0].lon)
    assert order is not None and order.speed_m_s == pytest.approx(0.4 * 7.0)  # harbour
    mid = route.direct(leg2[0].lat, leg2[0].lon, 62.0, 300_000.0)
    nav.along_m = 300_000.0
    order = nav.update(10000.0, *mid)
    assert order is not None and order.speed_m_s == pytest.approx(0.74 * 7.0)  # leg 2: controller 2 band
    with pytest.raises(ValueError):
        route.one_leg(CROSSING, 4)
