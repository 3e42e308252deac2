"""The data frames the nodes send, decoded by PyPI `n2k` 0.5.0: a port of ttlappalainen's NMEA2000 C++
library, a lineage independent of canboat (whose tables ours and nmea2000's both come from)."""

from __future__ import annotations

import n2k.message as n2k_message
import n2k.messages as n2k_messages
import pytest

from bus.n2k import pgns, systime, units


def _msg(pgn: int, si: dict):
    payload = pgns.encode_raw(pgn, units.from_si(pgn, si))
    ours = units.to_si(pgn, pgns.decode_raw(pgn, payload))
    return n2k_message.Message(source=5, priority=2, pgn=pgn, data=bytearray(payload)), ours


def _code(v):
    return None if v is None else int(v.value if hasattr(v, "value") else v)


def test_heading_rate_speed_position_cog():
    m, ours = _msg(
        127250, {"sid": 3, "heading": 1.2345, "deviation": None, "variation": -0.0436, "reference": 0}
    )
    r = n2k_messages.parse_n2k_heading(m)
    assert r.heading == pytest.approx(ours["heading"]) and r.variation == pytest.approx(ours["variation"])
    assert r.deviation is None and r.sid == 3 and _code(r.ref) == 0
    m, ours = _msg(127251, {"sid": 3, "rate": -0.0123})
    assert n2k_messages.parse_n2k_rate_of_turn(m).rate_of_turn == pytest.approx(ours["rate"], abs=1e-9)
    m, ours = _msg(128259, {"sid": 3, "speedWaterReferenced": 7.25, "speedWaterReferencedType": 0})
    r = n2k_messages.parse_n2k_boat_speed(m)
    assert r.water_referenced == pytest.approx(7.25) and r.ground_referenced is None and _code(r.swrt) == 0
    m, ours = _msg(129025, {"latitude": 35.7123456, "longitude": -0.654321})
    r = n2k_messages.parse_n2k_lat_long_rapid(m)
    assert r.latitude == pytest.approx(ours["latitude"]) and r.longitude == pytest.approx(ours["longitude"])
    m, ours = _msg(129026, {"sid": 3, "cogReference": 0, "cog": 3.1001, "sog": 7.11})
    r = n2k_messages.parse_n2k_cog_sog_rapid(m)
    assert (r.cog, r.sog, _code(r.heading_reference)) == (pytest.approx(3.1001), pytest.approx(7.11), 0)


@pytest.mark.parametrize(
    "si",
    [
        {"instance": 0, "directionOrder": 0, "position": 0.1047},  # steering gear
        {"instance": 0, "directionOrder": 2, "angleOrder": -0.2094},  # autopilot order
    ],
)
def test_rudder(si):
    m, ours = _msg(127245, si)
    r = n2k_messages.parse_n2k_rudder(m)
    assert r.rudder_position == (None if ours["position"] is None else pytest.approx(ours["position"]))
    assert r.angle_order == (None if ours["angleOrder"] is None else pytest.approx(ours["angleOrder"]))
    assert _code(r.rudder_direction_order) == ours["directionOrder"]


def test_heading_track_control():
    si = {
        "rudderLimitExceeded": 1,
        "offHeadingLimitExceeded": 0,
        "override": 0,
        "steeringMode": 4,
        "turnMode": 0,
        "headingReference": 0,
        "commandedRudderDirection": 1,
        "commandedRudderAngle": 0.0873,
        "headingToSteerCourse": 0.7854,
        "rudderLimit": 0.6109,
        "offHeadingLimit": 0.3491,
        "vesselHeading": 0.7,
    }
    m, ours = _msg(127237, si)
    r = n2k_messages.parse_n2k_heading_track_control(m)
    assert _code(r.rudder_limit_exceeded) == 1 and _code(r.off_heading_limit_exceeded) == 0
    assert _code(r.steering_mode) == 4 and _code(r.turn_mode) == 0
    assert _code(r.commanded_rudder_direction) == 1
    assert r.commanded_rudder_angle == pytest.approx(ours["commandedRudderAngle"])
    assert r.heading_to_steer_course == pytest.approx(ours["headingToSteerCourse"])
    assert r.rudder_limit == pytest.approx(ours["rudderLimit"])
    assert r.off_heading_limit == pytest.approx(ours["offHeadingLimit"])
    assert r.vessel_heading == pytest.approx(ours["vesselHeading"])
    assert r.track is None and r.radius_of_turn_order is None and r.off_track_limit is None


def test_system_time():
    payload = pgns.encode_raw(126992, systime.system_time_fields(1_700_000_000.25, sid=4))
    r = n2k_messages.parse_n2k_system_time(
        n2k_message.Message(source=5, priority=3, pgn=126992, data=bytearray(payload))
    )
    assert r.system_date * 86400 + r.system_time == pytest.approx(1_700_000_000.25)
    assert _code(r.time_source) == 5 and r.sid == 4
