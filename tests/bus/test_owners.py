"""One owner for each small truth of the wire (docs/architecture.md, "Owners"): the identifier's PGN
(`bus.n2k.ids`), the sentinels (`bus.n2k.pgns`), the knot and the sensor sentences (`bus.nmea0183`), the
candump line (`bus.logfiles`) and the bus load (`bus.busload`)."""

from __future__ import annotations

import math

import can
from hypothesis import given
from hypothesis import strategies as st

from bus import nmea0183 as n
from bus.busload import LoadMeter, bus_load
from bus.logfiles import candump_id, candump_line, candump_time, format_candump, parse_candump
from bus.n2k import ids, pgns


@given(st.integers(0, 0xFFFFFFFF))
def test_split_plain_and_pgn_of_are_split(can_id):
    s = ids.split(can_id)
    assert ids.split_plain(can_id) == tuple(s)
    assert ids.pgn_of(can_id) == s.pgn


def test_sentinels_are_those_of_the_field_types():
    for bits, signed, na, err, top in [
        (16, False, pgns.U16_NA, pgns.U16_ERR, pgns.U16_MAX),
        (16, True, pgns.S16_NA, pgns.S16_ERR, pgns.S16_MAX),
        (32, True, pgns.S32_NA, pgns.S32_ERR, pgns.S32_MAX),
    ]:
        f = pgns.Field("x", 0, bits, signed)
        assert (na, err, top) == (pgns.na_value(f), pgns.error_value(f), pgns.max_valid(f))
    f = pgns.Field("x", 0, 32)
    assert (pgns.U32_NA, pgns.U32_MAX) == (pgns.na_value(f), pgns.max_valid(f))
    assert pgns.na_value(pgns.PGNS[127245].field("angleOrder")) == pgns.S16_NA
    assert pgns.na_value(pgns.PGNS[127250].field("heading")) == pgns.U16_NA


def test_the_knot():
    assert n.KNOT == 1852.0 / 3600.0 and n.NM == 1852.0
    assert math.isclose(n.KN_PER_M_S * n.KNOT, 1.0, rel_tol=1e-15)
    assert n.KMH_PER_KN == 1.852 and math.isclose(n.KNOT * 3.6, n.KMH_PER_KN, rel_tol=1e-15)


def test_measured_sentences_send_what_the_sensor_measured():
    assert n.hdt(math.radians(359.999), measured=True).startswith("$HEHDT,0.00,T*")  # was 360.00
    assert n.hdt(-1e-6, measured=True).startswith("$HEHDT,0.00,T*")  # was -0.00
    assert n.hdt(math.radians(359.99), measured=True).startswith("$HEHDT,359.99,T*")
    assert n.hdt(math.nan, measured=True).startswith("$HEHDT,nan,T*")  # a fault, as measured
    assert n.hdt(math.radians(380), measured=True).startswith("$HEHDT,380.00,T*")  # a spike, as measured
    assert n.rot(math.nan, measured=True).startswith("$HEROT,nan,A*")
    assert n.rsa(math.nan, talker="RC", measured=True).startswith("$RCRSA,nan,A,,V*")
    assert n.vhw(6.0, measured=True) == n.vhw(6.0)  # a good value: the same as the strict builder
    line = n.rmc(1_780_272_000.0 + 8, 37.99999999999, 5.0, 6.26, math.radians(89.9), (2026, 6, 1),
                 mode="A", measured=True)
    assert ",3760.0000,N,00500.0000,E," in line  # minutes as measured (not carried into the degrees)
    assert ",3800.0000,N," in n.rmc(8, 37.99999999999, 5.0, 6.26, 1.0)  # the strict builder carries
    assert ",V,,,,,nan,nan,010626,,,A*" in n.rmc(0, math.nan, math.nan, math.nan, math.nan, (2026, 6, 1),
                                                  mode="A", measured=True)
    for line in (n.hdt(1.0, measured=True), n.rot(0.01, measured=True), n.vhw(6.0, measured=True),
                 n.rsa(0.1, talker="RC", measured=True), n.vtg(1.0, 6.0, measured=True),
                 n.rmc(8, 37.5, -5.25, 6.26, 1.0, mode="A", measured=True)):
        n.parse_line(line)  # checksum and fields as the strict parser wants them
    assert n.tick_marker(42) == "$PSSTK,42*" + f"{n.checksum('PSSTK,42'):02X}"


@given(st.floats(1.0e9, 2.1e9))
def test_candump_time_is_the_six_decimals_of_an_epoch_time(t):
    assert candump_time(t) == f"({t:.6f})"


def test_candump_line_is_format_candump():
    m = can.Message(timestamp=1_780_272_000.1, arbitration_id=0x09F10D0B, data=bytes(range(8)),
                    is_extended_id=True)
    assert candump_line(m.timestamp, "vcan0", m.arbitration_id, m.data) == format_candump(m, "vcan0")
    assert format_candump(m, "vcan0") == "(1780272000.100000) vcan0 09F10D0B#0001020304050607"
    assert candump_id(0x123, extended=False) == "123"
    back = parse_candump(format_candump(m, "vcan0"))
    assert back is not None and back.arbitration_id == m.arbitration_id and bytes(back.data) == m.data


def test_load_meter_counts_the_exact_lengths():
    frames = [can.Message(timestamp=0.01 * k, arbitration_id=0x09F10D00 + (k % 3), data=bytes([k % 256] * 8),
                          is_extended_id=True) for k in range(500)]
    meter = LoadMeter(memo_size=64)
    for m in frames:
        meter.on_message_received(m)
    ref = bus_load(frames)
    assert (meter.frames, meter.bits) == (ref.frames, ref.bits) == (500, ref.bits)
    assert 500 * 131 < meter.bits < 500 * 160  # between the unstuffed length and the worst case
