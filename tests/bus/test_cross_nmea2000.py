"""Every kind of frame the project sends, put on a virtual bus by `N2kNode`, decoded by PyPI nmea2000
(an independent decoder, canboat 9 database) to the same values."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nmea2000 import NMEA2000Decoder
from nmea2000.consts import FieldTypes

from bus.logfiles import format_candump
from bus.n2k import pgns, units
from bus.n2k.claim import make_name
from bus.n2k.node import N2kNode, ProductInfo

# SI values per PGN the nodes send (plant sensors, steering gear, autopilot, panel, lockstep clock)
SENT = [
    (127250, {"sid": 3, "heading": 1.2345, "deviation": None, "variation": -0.0436, "reference": 0}),
    (127251, {"sid": 3, "rate": -0.0123}),
    (127245, {"instance": 0, "directionOrder": 0, "position": 0.1047}),  # steering gear feedback
    (127245, {"instance": 0, "directionOrder": 2, "angleOrder": -0.2094}),  # autopilot order
    (128259, {"sid": 3, "speedWaterReferenced": 7.25, "speedWaterReferencedType": 0}),
    (129025, {"latitude": 35.7123456, "longitude": -0.6543210}),
    (129026, {"sid": 3, "cogReference": 0, "cog": 3.1001, "sog": 7.11}),
    (
        127237,
        {  # autopilot status
            "rudderLimitExceeded": 1,
            "offHeadingLimitExceeded": 0,
            "offTrackLimitExceeded": None,
            "override": 0,
            "steeringMode": 4,
            "turnMode": 0,
            "headingReference": 0,
            "commandedRudderDirection": 1,
            "commandedRudderAngle": 0.0873,
            "headingToSteerCourse": 0.7854,
            "track": None,
            "rudderLimit": 0.6109,
            "offHeadingLimit": 0.3491,
            "radiusOfTurnOrder": None,
            "rateOfTurnOrder": None,
            "offTrackLimit": None,
            "vesselHeading": 0.7,
        },
    ),
    (127237, {"steeringMode": 3, "headingToSteerCourse": 6.2, "rudderLimit": 0.35}),  # panel command
    (126992, {"sid": 7, "source": 5, "date": 20435, "time": 45296.1234}),
]


def _frames(new_bus, clock, sends):
    tx, spy = new_bus(), new_bus()
    node = N2kNode(
        tx,
        make_name("autopilot", 4242),
        42,
        clock=clock,
        heartbeat_interval=1.0,
        product_info=ProductInfo(model_id="AP model", software_version="1.2.3", serial_code="S1"),
    )
    node.start()
    clock.advance(0.3)
    node.poll()
    assert node.claimed
    for pgn, si in sends:
        assert node.send(pgn, units.from_si(pgn, si))
    return node, spy


def _compare(ours: dict, theirs_msg, pgn):
    theirs = {f.id: f for f in theirs_msg.fields}
    for k, v in ours.items():
        f = theirs[k]
        if v is None:
            assert f.value is None, (pgn, k, f.value)
        elif isinstance(v, str):
            assert f.value == v, (pgn, k)
        elif f.type in (FieldTypes.LOOKUP, FieldTypes.DATE, FieldTypes.TIME, FieldTypes.INDIRECT_LOOKUP):
            assert f.raw_value == pytest.approx(v, abs=1e-9), (pgn, k, f.raw_value, v)
        else:
            assert f.value == pytest.approx(v, rel=1e-9, abs=1e-12), (pgn, k, f.value, v)


@pytest.mark.parametrize("path", ["message", "candump_line"])
def test_sent_frames_decode_the_same_in_nmea2000(new_bus, clock, drain, path):
    node, spy = _frames(new_bus, clock, SENT)
    node.request(126996)  # a request from us: 59904
    frames = drain(spy)
    dec = NMEA2000Decoder(units="si")
    got = []
    for f in frames:
        r = dec.decode(f if path == "message" else format_candump(f, "vcan0"))
        if r is not None:
            got.append(r)
    by_pgn = [r.PGN for r in got]
    assert by_pgn[:2] == [60928, 126993]  # claim, first heartbeat
    data = [r for r in got if r.PGN not in (60928, 126993, 59904)]
    assert [r.PGN for r in data] == [p for p, _ in SENT]
    for (pgn, si), r in zip(SENT, data, strict=True):
        assert r.source == 42 and r.destination == 255 and r.priority == pgns.get(pgn).priority
        ours = units.to_si(pgn, pgns.decode_raw(pgn, pgns.encode_raw(pgn, units.from_si(pgn, si))))
        _compare(ours, r, pgn)
        for k, v in si.items():  # and the values are what was meant, within one step
            if isinstance(v, float):
                res = pgns.get(pgn).field(k).resolution
                assert ours[k] == pytest.approx(v, abs=res / 2 + 1e-12)
    claim = got[0]
    assert {f.id: f.raw_value for f in claim.fields}["deviceFunction"] == 150
    req = [r for r in got if r.PGN == 59904][0]
    assert {f.id: f.value for f in req.fields}["pgn"] == 126996


def test_network_answers_decode_the_same(new_bus, clock, drain):
    """Product information, PGN list, NAK and heartbeat as the node sends them, through nmea2000."""
    node, spy = _frames(new_bus, clock, [])
    asker = N2kNode(new_bus(), make_name("panel", 7), 60, clock=clock, heartbeat_interval=None)
    asker.start()
    clock.advance(0.3)
    asker.poll()
    node.poll()
    asker.request(126996, dst=42)
    asker.request(126464, dst=42)
    asker.request(130306, dst=42)  # unsupported, addressed: NAK
    node.poll()
    dec = NMEA2000Decoder(units="si")
    got = [r for r in (dec.decode(f) for f in drain(spy)) if r is not None]
    pi = [r for r in got if r.PGN == 126996 and r.source == 42][0]
    vals = {f.id: f.value for f in pi.fields}
    assert vals["modelId"] == "AP model" and vals["softwareVersionCode"] == "1.2.3"
    assert vals["modelSerialCode"] == "S1" and vals["nmea2000Version"] == pytest.approx(2.1)
    nak = [r for r in got if r.PGN == 59392][0]
    assert nak.source == 42 and nak.destination == 60
    assert {f.id: f.raw_value for f in nak.fields}["control"] == 1
    assert {f.id: f.value for f in nak.fields}["pgn"] == 130306
    pl = [r for r in got if r.PGN == 126464][0]
    items = [f.value for f in pl.fields if f.id == "##list##"][0]
    listed = [item["pgn"].value for item in items]
    assert 60928 in listed and 126996 in listed and 126993 in listed
    hb = [r for r in got if r.PGN == 126993 and r.source == 42][0]
    assert {f.id: f.value for f in hb.fields}["dataTransmitOffset"] == pytest.approx(1.0)


@settings(max_examples=60, deadline=None)
@given(
    heading=st.floats(0, 6.2831),
    rate=st.floats(-1.0, 1.0),
    rudder=st.floats(-0.6, 0.6),
    hts=st.one_of(st.none(), st.floats(0, 6.2831)),
    mode=st.integers(0, 5),
)
def test_random_values_agree_with_nmea2000(heading, rate, rudder, hts, mode):
    import can

    from bus.n2k import ids
    from bus.n2k.fastpacket import split_frames

    dec = NMEA2000Decoder(units="si")
    cases = [
        (127250, {"sid": 1, "heading": heading, "reference": 0}),
        (127251, {"sid": 1, "rate": rate}),
        (127245, {"instance": 0, "angleOrder": rudder, "position": -rudder}),
        (
            127237,
            {
                "steeringMode": mode,
                "headingToSteerCourse": hts,
                "commandedRudderAngle": rudder,
                "vesselHeading": heading,
            },
        ),
    ]
    for pgn, si in cases:
        payload = pgns.encode_raw(pgn, units.from_si(pgn, si))
        ours = units.to_si(pgn, pgns.decode_raw(pgn, payload))
        frames = split_frames(payload, 0) if pgns.get(pgn).fast else [payload]
        r = None
        for fr in frames:
            r = dec.decode(can.Message(arbitration_id=ids.compose(2, pgn, 9), is_extended_id=True, data=fr))
        assert r is not None
        _compare(ours, r, pgn)
        if si.get("heading") is not None:
            # within half an LSB: a value exactly on the half (0.04605 rad) may round either way
            assert math.isclose(ours["heading"], si["heading"], abs_tol=5e-5 * (1 + 1e-9))
