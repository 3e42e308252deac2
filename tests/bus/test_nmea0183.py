"""NMEA 0183: checksums, the sentences pynmea2 lacks, strict parsing, builders, SI values, the gate."""

from __future__ import annotations

import logging
import math

import pynmea2
import pytest

from bus import nmea0183 as n
from bus.nmea0183 import NmeaError, SentenceGate, parse_line, to_si


def _cs(body: str) -> str:
    return f"${body}*{n.checksum(body):02X}"


@pytest.mark.parametrize(
    ("line", "cs"),
    [
        ("$HEHDT,123.4,T*2B", 0x2B),
        ("$HETHS,123.4,A*29", 0x29),
        ("$HEROT,-3.2,A*07", 0x07),
        ("$AGRSA,-5.0,A,,V*57", 0x57),
    ],
)
def test_reference_checksums(line, cs):
    assert n.checksum(line[1 : line.index("*")]) == cs
    s = parse_line(line)
    assert n.render(s) == line


def test_new_sentence_classes_are_registered_with_pynmea2():
    for name in ("THS", "HTC", "HTD", "ALR", "ALF", "ACN", "HBT"):
        assert name in pynmea2.TalkerSentence.sentence_types
    s = pynmea2.parse("$HETHS,123.4,A*29")
    assert s.heading == pytest.approx(123.4) and s.mode == "A"


def test_si_values_and_signs():
    assert to_si(parse_line("$HEHDT,123.4,T*2B"))["heading"] == pytest.approx(math.radians(123.4))
    r = to_si(parse_line(_cs("HEROT,-180.0,A")))
    assert r["rot"] == pytest.approx(-math.radians(3.0)) and r["valid"]  # degrees per MINUTE on the wire
    v = to_si(parse_line(_cs("VWVHW,,T,,M,10.00,N,18.52,K")))
    assert v["stw"] == pytest.approx(10 * 1852 / 3600) and v["heading"] is None
    assert to_si(parse_line(_cs("VWVHW,,T,,M,,N,36.0,K")))["stw"] == pytest.approx(10.0)
    a = to_si(parse_line("$AGRSA,-5.0,A,,V*57"))
    assert a["rudder"] == pytest.approx(-math.radians(5)) and a["valid"] and not a["valid_port"]
    g = to_si(parse_line(_cs("GPRMC,123519,A,4807.038,N,01131.000,W,022.4,084.4,230394,003.1,W")))
    assert g["lat"] == pytest.approx(48.1173) and g["lon"] == pytest.approx(-11.516666, abs=1e-6)
    assert g["sog"] == pytest.approx(22.4 * 1852 / 3600) and g["cog"] == pytest.approx(math.radians(84.4))
    t = to_si(parse_line(_cs("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K,A")))
    assert t["cog"] == pytest.approx(math.radians(54.7)) and t["sog"] == pytest.approx(5.5 * 1852 / 3600)


def test_builders_roundtrip():
    cases = [
        (n.hdt(math.radians(359.999)), "heading", 0.0),
        (n.hdt(2.0), "heading", 2.0),
        (n.ths(1.0), "heading", 1.0),
        (n.rot(0.01), "rot", 0.01),
        (n.vhw(6.2), "stw", 6.2),
        (n.rsa(-0.0873), "rudder", -0.0873),
        (n.vtg(2.1817, 6.0), "sog", 6.0),
    ]
    for line, key, value in cases:
        assert len(line) + 2 <= 82 and "*" in line
        got = to_si(parse_line(line))[key]
        assert got == pytest.approx(value, abs=2e-3), line
    rmc = to_si(parse_line(n.rmc(45296.5, 60.1234567, -24.9876543, 6.0, 2.1817)))
    assert rmc["lat"] == pytest.approx(60.1234567, abs=1e-6) and rmc["lon"] == pytest.approx(
        -24.9876543, abs=1e-6
    )
    assert n.rot(math.nan).endswith(",V*" + n.rot(math.nan)[-2:])


def test_htc_htd_roundtrip():
    line = n.htc(
        mode="H",
        heading_to_steer=math.radians(130),
        rudder_limit=math.radians(35),
        off_heading_limit=math.radians(20),
    )
    v = to_si(parse_line(line))
    assert v["mode"] == "H" and v["heading_to_steer"] == pytest.approx(math.radians(130), abs=1e-3)
    assert v["rudder_limit"] == pytest.approx(math.radians(35), abs=1e-3) and v["rudder"] is None
    line = n.htd(
        mode="S",
        rudder=-0.1,
        rudder_limit=0.6,
        heading_to_steer=1.0,
        vessel_heading=2.0,
        rudder_exceeded=True,
    )
    v = to_si(parse_line(line))
    assert (
        v["rudder"] == pytest.approx(-0.1, abs=1e-3)
        and v["rudder_exceeded"]
        and not v["off_heading_exceeded"]
    )
    assert v["vessel_heading"] == pytest.approx(2.0, abs=1e-3)
    with pytest.raises(ValueError):
        n.htc(mode="X")


def test_alerts_text_heartbeat():
    for line in (
        n.alr(3600, 3, True, False, "OFF HEADING"),
        n.alf(3600, 1234, "Heading sensor lost"),
        n.acn(10, 1234),
        n.hbt(1.0, True, 12),
        n.txt("hello"),
    ):
        assert parse_line(line).sentence_type == line[3:6]
    assert to_si(parse_line(n.alf(1, 77, "x", state="A")))["state"] == "A"
    assert to_si(parse_line(n.txt("autopilot engaged")))["text"] == "autopilot engaged"


def test_builders_enforce_82_characters():
    with pytest.raises(NmeaError) as e:
        n.txt("x" * 70)
    assert e.value.reason == "too_long"
    assert len(n.txt("x" * 58)) + 2 <= 82


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        ("", "empty"),
        ("$HEHDT,123.4,T*2C", "checksum_wrong"),
        ("$HEHDT,123.4,T", "checksum_missing"),
        ("$HEHDT,123.4,T*2", "truncated"),
        (_cs("HEHDT"), "truncated"),
        (_cs("HEHTC,V,,,H"), "truncated"),
        ("$HEHDT," + "1" * 80 + "*00", "too_long"),
        ("$HEH\x00DT,1,T*00", "binary"),
        (b"\xff\xfe$HEHDT", "binary"),
        ("HEHDT,123.4,T*2B", "no_start"),
        (_cs("XXHDT,1.0,T"), "unknown_talker"),
        (_cs("HEQQQ,1.0"), "unknown_sentence"),
        (_cs("PGRME,1,2"), "unknown_sentence"),
        (_cs("HEHDT,abc,T"), "bad_field"),
        (_cs("HEHDT,inf,T"), "bad_field"),
        (_cs("HEHDT,361.0,T"), "out_of_range"),
        (_cs("HEHDT,-1.0,T"), "out_of_range"),
        (_cs("HEROT,99999,A"), "out_of_range"),
        (_cs("HEROT,1.0,X"), "out_of_range"),
        (_cs("AGRSA,95.0,A,,V"), "out_of_range"),
        (_cs("GPRMC,123519,A,9107.038,N,01131.000,E,022.4,084.4,230394,,"), "out_of_range"),
        (_cs("GPRMC,123519,A,4867.038,N,01131.000,E,022.4,084.4,230394,,"), "out_of_range"),
        ("$HEHDT,1*,T*00", "malformed"),
    ],
)
def test_bad_input_reasons(line, reason):
    with pytest.raises(NmeaError) as e:
        parse_line(line)
    assert e.value.reason == reason


def test_gate_counts_and_rate_limits_logging(caplog):
    t = [0.0]
    gate = SentenceGate(log_interval=10.0, clock=lambda: t[0])
    good = "$HEHDT,123.4,T*2B"
    with caplog.at_level(logging.WARNING, logger="bus.nmea0183"):
        for _ in range(100):
            assert gate.feed(good) is not None
            assert gate.feed("$HEHDT,123.4,T*2C") is None
            assert gate.feed(b"\x00\x01garbage") is None
            t[0] += 0.5
        t[0] += 10.0
        gate.feed("$HEHDT,123.4,T*2C")
    assert gate.counters["accepted"] == 100
    assert gate.counters["checksum_wrong"] == 101 and gate.counters["binary"] == 100
    assert gate.dropped == 201
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert 4 <= len(warnings) <= 14  # not 201
    assert any("more since the last report" in r.getMessage() for r in warnings)


def test_gate_filters_sentences():
    gate = SentenceGate(sentences={"HDT"})
    assert gate.feed("$HEHDT,123.4,T*2B") is not None
    assert gate.feed("$HEROT,-3.2,A*07") is None and gate.counters["unknown_sentence"] == 1
    # pynmea2 knows GGA, the project gate does not accept it by default
    gga = _cs("GPGGA,184353.07,1929.045,S,02410.506,E,1,04,2.6,100.00,M,-33.9,M,,0000")
    assert SentenceGate().feed(gga) is None
    assert SentenceGate(sentences=None).feed(gga) is not None
