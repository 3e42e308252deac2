"""HAL input validation and command acceptance, without a bus."""

from __future__ import annotations

import math

from bus.n2k import proprietary as status_pgn
from bus.n2k.pgns import encode_raw
from firmware.core import io as core_io
from firmware.hal import wire
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.n0183_in import N0183Input
from firmware.hal.n2k_in import N2kInput
from firmware.hal.outputs import alr_sentence, htd_sentence, txt_sentences
from firmware.node import Codes


def nmea(body: str) -> str:
    c = 0
    for ch in body.encode():
        c ^= ch
    return f"${body}*{c:02X}"


def drv(ports=("local:panel",), **kw):
    latch = InputLatch()
    pol = AcceptPolicy.parse([f"port:{p}" for p in ports] + ["addr:30"])
    return latch, N0183Input(latch, Codes, pol, heading=True, speed=True, **kw)


def test_hdt_rot_vhw_to_wire_units():
    latch, d = drv()
    d.feed(nmea("HEHDT,90.00,T"), "local:s")
    d.feed(nmea("HEROT,-30.0,A"), "local:s")
    d.feed(nmea("VWVHW,,T,,M,10.00,N,18.52,K"), "local:s")
    inp = core_io.Inputs()
    latch.fill(inp)
    assert inp.heading == round(math.pi / 2 * 1e4) and inp.heading_fresh == 1
    assert inp.rot == round(math.radians(-0.5) / 3.125e-8) and inp.rot_fresh == 1
    assert inp.stw == round(10 * 1852 / 3600 * 100) and inp.stw_fresh == 1
    latch.fill(inp)  # no new sample: flags down, last values kept
    assert (inp.heading_fresh, inp.rot_fresh, inp.stw_fresh) == (0, 0, 0)


def test_bad_sentences_dropped_and_counted_never_reach_core():
    latch, d = drv()
    good = nmea("HEHDT,10.00,T")
    d.feed(good, "s")
    bad = [
        nmea("HEHDT,nan,T"),  # NaN
        nmea("HEHDT,400.0,T"),  # out of range
        nmea("HEHDT,-1.0,T"),
        nmea("HEHDT,,T"),  # empty
        good[:-2] + "00",  # wrong checksum
        good.split("*")[0],  # no checksum
        "$HEHDT,1" + "0" * 90 + ",T*00",  # too long
        "\x00\xff garbage",
        nmea("HEROT,5.0,V"),  # invalid status
        nmea("HEROT,999999.0,A"),  # absurd rate
        nmea("HEROT,1e2,A"),  # an exponent: not a plain decimal (the C node's rule): as if empty
        nmea("VWVHW,,T,,M,-3.0,N,,K"),  # negative speed
        nmea("VWVHW,,T,,M,inf,N,,K"),
        nmea("HEHDT"),  # missing fields
        nmea("HEHDT,10.0,M"),  # not true
        nmea("QQHDT,10.0,T"),  # unknown talker
    ]
    for line in bad:
        d.feed(line, "s")
    inp = core_io.Inputs()
    latch.fill(inp)
    assert inp.heading == round(math.radians(10) * 1e4)  # the one good sample, nothing else
    assert inp.rot_fresh == 0 and inp.stw_fresh == 0
    dr = latch.drops
    assert dr["heading.nan"] == 1 and dr["heading.range"] == 2 and dr["heading.empty"] == 1
    assert dr["n0183.checksum"] == 1 and dr["n0183.no_checksum"] == 1 and dr["n0183.too_long"] == 1
    assert dr["n0183.framing"] == 1 and dr["rot.status"] == 1 and dr["rot.range"] == 1
    assert dr["rot.empty"] == 1
    assert dr["stw.range"] == 1 and dr["stw.nan"] == 1 and dr["n0183.fields"] == 1
    assert dr["heading.reference"] == 1 and dr["n0183.talker"] == 1
    assert sum(dr.values()) == len(bad)


def test_htc_only_from_configured_port():
    latch, d = drv()
    htc = nmea("IIHTC,V,,,S,,15.0,,,,45.0,,,T")
    d.feed(htc, "udp:127.0.0.1:9")  # not accepted
    assert not latch.commands and latch.ignored["n0183.HTC"] == 1
    d.feed(htc, "local:panel")
    assert list(latch.commands) == [
        (Codes.SET_RUDDER_LIMIT, round(math.radians(15) * 1e4)),
        (Codes.ENGAGE, 0),
        (Codes.SET_HEADING, round(math.radians(45) * 1e4)),
    ]
    d.feed(nmea("IIACN,120000.00,,,,A,C"), "local:panel")
    assert latch.commands[-1] == (Codes.ACK, 0)


def n2k(**kw):
    latch = InputLatch()
    table = {30: 0x1234, 40: 0x9999}
    pol = AcceptPolicy.parse(["name:0x1234"])
    return latch, N2kInput(latch, Codes, pol, heading=True, speed=True, name_table=table, **kw)


def test_n2k_sentinels_range_and_stale_sid():
    latch, d = n2k()
    d.feed(127250, 10, encode_raw(127250, {"sid": 1, "heading": 65535, "reference": 0}))  # n/a
    d.feed(127250, 10, encode_raw(127250, {"sid": 2, "heading": 65534, "reference": 0}))  # error
    d.feed(127250, 10, encode_raw(127250, {"sid": 3, "heading": 63000, "reference": 0}))  # > 2 pi
    d.feed(127250, 10, encode_raw(127250, {"sid": 4, "heading": 1000, "reference": 1}))  # magnetic
    d.feed(127250, 10, encode_raw(127250, {"sid": 5, "heading": 1000, "reference": 0}))  # good
    d.feed(127250, 10, encode_raw(127250, {"sid": 5, "heading": 2000, "reference": 0}))  # repeated SID
    d.feed(127251, 10, encode_raw(127251, {"sid": 5, "rate": 0x7FFFFFFE}))
    d.feed(127251, 10, encode_raw(127251, {"sid": 6, "rate": 2 ** 30}))  # 33 rad/s
    d.feed(128259, 12, encode_raw(128259, {"sid": 1, "speedWaterReferenced": 5000}))  # 50 m/s
    d.feed(127245, 11, encode_raw(127245, {"instance": 0, "position": 0x7FFF}))
    d.feed(127245, 11, encode_raw(127245, {"instance": 0, "position": -9000}))  # -51.6 deg
    d.feed(127250, 10, b"\x01\x02")  # undecodable
    inp = core_io.Inputs()
    latch.fill(inp)
    assert inp.heading == 1000 and inp.heading_fresh == 1
    assert (inp.rot_fresh, inp.stw_fresh, inp.rudder_fresh) == (0, 0, 0)
    dr = latch.drops
    assert dr["heading.na"] == 1 and dr["heading.error"] == 1 and dr["heading.range"] == 1
    assert dr["heading.reference"] == 1 and dr["heading.stale"] == 1
    assert dr["rot.error"] == 1 and dr["rot.range"] == 1 and dr["stw.range"] == 1
    assert dr["rudder.na"] == 1 and dr["rudder.range"] == 1 and dr["n2k.undecodable"] == 1


def test_127237_commands_only_from_accepted_name():
    latch, d = n2k()
    cmd = encode_raw(127237, {"steeringMode": 3, "headingToSteerCourse": 12345, "rudderLimit": 3000})
    d.feed(127237, 40, cmd)  # a NAME not configured
    d.feed(127237, 50, cmd)  # no claim seen at all
    assert not latch.commands and sum(latch.ignored.values()) == 2
    d.feed(127237, 30, cmd)
    assert list(latch.commands) == [(Codes.SET_RUDDER_LIMIT, 3000), (Codes.ENGAGE, 0),
                                    (Codes.SET_HEADING, 12345)]
    d.feed(status_pgn.COMMAND_PGN, 30, status_pgn.encode_command(status_pgn.CMD_ACK))
    assert latch.commands[-1] == (Codes.ACK, 0)


def test_accept_policy_parse_errors():
    import pytest

    from bus.cli_common import UsageError

    for bad in ["name:zz", "addr:300", "port:", "bogus:1"]:
        with pytest.raises(UsageError):
            AcceptPolicy.parse([bad])
    p = AcceptPolicy.parse(["addr:30,port:local:x"])
    assert p.addresses == {30} and p.ports == {"local:x"}


def test_status_sentences_parse_with_the_bus_parser_and_fit():
    from bus.nmea0183 import parse_line

    out = core_io.Outputs()
    out.mode = core_io.MODE_AUTO
    out.rudder_order_valid = 1
    out.rudder_order = -1234
    out.heading_to_steer = 15000
    out.rudder_limit = 3491
    out.off_heading_limit = 1745
    out.rot_preset = 167552
    s = htd_sentence(out, 14000, True)
    assert len(s) + 2 <= 82
    msg = parse_line(s)
    assert msg.sentence_type == "HTD" and msg.data[3] == "S" and msg.data[2] == "L"
    for line in [alr_sentence(3600.5, 1, True, False), *txt_sentences("x" * 130)]:
        assert len(line) + 2 <= 82
        parse_line(line)


def test_hal_splitter_rejects_what_the_bus_parser_rejects():
    """The HAL's lean splitter and bus.nmea0183.parse_line agree on framing and checksum errors."""
    import pytest

    from bus.nmea0183 import NmeaError, parse_line

    good = nmea("HEHDT,10.00,T")
    for line in [good[:-2] + "00", good.split("*")[0], "$HEHDT,1" + "0" * 90 + ",T*00", "HEHDT,1,T*00",
                 good[:-1], "$HE\x01DT,1,T*00"]:
        with pytest.raises(NmeaError):
            parse_line(line)
        latch, d = drv()
        d.feed(line, "s")
        assert sum(latch.drops.values()) == 1 and not latch.heading_fresh, line


def test_wire_conversions_reject_non_finite():
    assert wire.heading_from_deg(float("nan")) is None
    assert wire.heading_from_deg(360.0) == 0
    assert wire.rot_from_deg_per_min(float("inf")) is None
    assert wire.stw_from_knots(float("nan")) is None
    assert wire.rudder_from_deg(50.0) is None


def test_huge_finite_numbers_are_dropped_not_raised():
    latch, d = drv()
    for body in ["VWVHW,,T,,M,inf,N,,K", "VWVHW,,T,,M,,N,1e308,K", "HEROT,1e308,A", "HEROT,-1e308,A",
                 "HEHDT,1e308,T"]:
        d.feed(nmea(body), "s")
    latch2, d2 = drv(rudder=True)
    d2.feed(nmea("RCRSA,1e308,A,,V"), "s")
    d2.feed(nmea("IIHTC,V,,,H,R,1e308,,,,,,,T"), "local:panel")
    assert sum(latch.drops.values()) == 5 and sum(latch2.drops.values()) == 2
    assert not latch2.commands or latch2.commands[0][0] != Codes.SET_RUDDER_LIMIT
