"""NMEA 0183 heading and speed into the C node (firmware/c/app/ap_n0183.c, a second UART; on the host test
board a queue of lines) against the Python HAL (firmware/hal/n0183_in.py, firmware/hal/n0183_num.py): the
same sentence rules and counters, the same wire values bit for bit, every frame the nodes send equal."""

from __future__ import annotations

import random
from functools import reduce
from operator import xor
from pathlib import Path

import pytest

from bus import nmea0183
from bus.devices.panel import PANEL_ADDRESS, PANEL_NAME
from bus.n2k import ids, pgns
from firmware.hal import c_node, wire
from firmware.hal import n0183_num as N

PANEL = PANEL_NAME.value


def test_integer_numbers_equal_the_float_conversions_on_every_sensor_value() -> None:
    """Every value the plant's sensors print (two decimals): each heading 0..360, each rate of turn within
    ±1 rad/s, each speed 0..60 kn gives the wire value of the floating-point conversions before, except
    two exact ties of knots (31.50, 49.50: the float's rounding of 1620.5 / 2546.5 was noise)."""
    for k in range(0, 36001):
        s = f"{k / 100:.2f}"
        assert N.heading_from_e4(N.decimal_e4(s)) == wire.heading_from_deg(float(s)), s  # type: ignore[arg-type]
    for k in range(-343770, 343771, 7):
        s = f"{k / 100:.2f}"
        assert N.rot_from_e4(N.decimal_e4(s)) == wire.rot_from_deg_per_min(float(s)), s  # type: ignore[arg-type]
    differ = [f"{k / 100:.2f}" for k in range(0, 6001)
              if N.stw_from_kn_e4(N.decimal_e4(f"{k / 100:.2f}")) != wire.stw_from_knots(k / 100)]  # type: ignore[arg-type]
    assert differ == ["31.50", "49.50"]


def test_decimal_text_rules() -> None:
    d = N.decimal_e4
    assert [d(s) for s in ("", "abc", "-", ".", "1e3", " 5", "5 ", "0x10", "1_0")] == ["empty"] * 9
    assert [d(s) for s in ("nan", "-NaN", "inf", "+Infinity", "INF")] == ["nan"] * 5
    assert d("1234567890") == "range" and d("0001234567.5") == 12345675000
    assert (d("5."), d(".5"), d("+.5"), d("-0.00"), d("12.345678")) == (50000, 5000, 5000, 0, 123456)
    assert N.heading_from_e4(3600000) == 0 and N.heading_from_e4(3600001) is None
    assert N.heading_from_e4(-1) is None and N.stw_from_kn_e4(-1) is None
    # 1 rad/s is 3437.74677 deg/min: the last 1e-4 step within it, the first beyond
    assert N.rot_from_e4(34377468) == wire.ROT_MAX and N.rot_from_e4(34377469) is None
    assert N.rot_from_e4(-34377468) == -wire.ROT_MAX and N.rot_from_e4(-40_000_001) is None


def _line(body: str, cs: str | None = None) -> str:
    return f"${body}*{reduce(xor, body.encode('latin-1'), 0):02X}" if cs is None else f"${body}*{cs}"


class Sensors:
    """A gyro and a log on NMEA 0183 misbehaving: values valid, NaN, out of range, in exponent form,
    garbage, empty; fields missing; bad checksums, framing, talkers, addresses; lines too long, with control
    or non-ASCII characters; tick markers good and bad; sentences the node does not read; and NMEA 2000
    heading frames that the NMEA 0183 wiring ignores."""

    def __init__(self, seed: int) -> None:
        self.r = random.Random(seed)
        self.t = 0

    def value(self, good: float, nd: int = 2) -> str:
        r = self.r
        k = r.random()
        if k < 0.8:
            return f"{good:.{nd}f}"
        return r.choice(["", "nan", "-inf", "1e2", "abc", "-5.00", "400.00", "99999999999", f" {good:.1f}",
                         f"{good:.6f}", "+12.5", ".5", "5.", "-0.00", "360.00", "9000.0", "-9000.0"])

    def lines(self) -> list[str]:
        r = self.r
        out = []
        hdg = r.uniform(0, 360)
        out.append(_line(f"HEHDT,{self.value(hdg)},{'T' if r.random() > 0.05 else 'M'}"))
        if r.random() < 0.3:
            out.append(_line(f"HETHS,{self.value(hdg)},{r.choice(['A', 'A', 'V', 'E'])}"))
        out.append(_line(f"HEROT,{self.value(r.uniform(-300, 300))},{'A' if r.random() > 0.05 else 'V'}"))
        kn = r.uniform(0, 25)
        kn_s = self.value(kn) if r.random() > 0.1 else ""
        out.append(_line(f"VWVHW,{hdg:.1f},T,,M,{kn_s},N,{self.value(kn * 1.852)},K"))
        k = r.random()
        if k < 0.05:
            out.append(_line("HEHDT,12.0,T", cs="00"))  # bad checksum
        elif k < 0.08:
            out.append("$HEHDT,12.0,T")  # no checksum
        elif k < 0.1:
            out.append(_line("HEHDT,12.0,T")[1:])  # no $
        elif k < 0.12:
            out.append(_line("HEHDT,12.0,T", cs="+F"))  # not two hex digits
        elif k < 0.14:
            out.append(_line("XXHDT,12.0,T"))  # unknown talker
        elif k < 0.16:
            out.append(_line("HEhdt,12.0,T"))  # lower-case address
        elif k < 0.18:
            out.append(_line("HEHDT," + "1" * 80 + ",T"))  # too long
        elif k < 0.2:
            out.append(_line("HEHDT,1\x072.0,T"))  # a control character
        elif k < 0.22:
            out.append(_line("HEHDT,1é2.0,T"))  # not ASCII
        elif k < 0.25:
            out.append(_line("HEHDT"))  # fields missing
        elif k < 0.27:
            out.append(_line("VWVHW,1.0,T,,M,,N"))  # no km/h field after an empty knots
        elif k < 0.3:
            out.append(_line("GPRMC,120000,A,3800.0,N,00500.0,E,5.0,90.0,010126,,"))  # not read
        elif k < 0.33:
            out.append(_line(r.choice(["PSSTK,12", "PSSTK,", "PSSTK,+3", "PSSTK", "PSSTK,1234567890",
                                       "PSSTK,x"])))
        elif k < 0.35:
            out.append(_line("HEHDT,12.0,T") + "\r\n")  # CR LF kept on the line
        r.shuffle(out) if r.random() < 0.1 else None
        return out

    def frames(self) -> list[tuple[int, bytes]]:
        r = self.r
        out = [(ids.compose(2, 127245, 13, 255), pgns.encode_raw(127245, {"instance": 0, "position": 100}))]
        if r.random() < 0.3:  # a gyro on NMEA 2000 too: not read with this wiring
            out.append((ids.compose(2, 127250, 10, 255),
                        pgns.encode_raw(127250, {"sid": 1, "heading": r.randrange(62832), "reference": 0})))
        return out

    def time(self) -> list[tuple[int, bytes]]:
        self.t += 1000
        return [(ids.compose(3, 126992, 12, 255), pgns.encode_raw(126992, {"sid": 1, "date": 20000,
                                                                        "time": self.t}))]

    def engage(self) -> list[tuple[int, bytes]]:
        from bus.n2k.fastpacket import split_frames

        payload = pgns.encode_raw(127237, {"steeringMode": 4, "headingToSteerCourse": 15708})
        return [(ids.compose(2, 127237, PANEL_ADDRESS, 255), f) for f in split_frames(payload, 1)]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_nmea0183_sensors_same_frames_and_counters(lib: Path, seed: int) -> None:
    """Lockstep, heading and speed from NMEA 0183 (`--heading-from n0183 --speed-from n0183`): the C node
    and the Python node take the same lines and frames, send the same frames and count the same drops."""
    s = Sensors(seed)
    boot: list[list[object]] = [[(ids.compose(6, 60928, PANEL_ADDRESS, 255), PANEL.to_bytes(8, "little"))]]
    batches = boot + [s.lines() + s.time() for _ in range(5)] + [s.lines() + s.engage() + s.time()]
    batches += [s.lines() + s.frames() + s.time() for _ in range(1000)]
    c, py = c_node.CNode(names=[PANEL], n0183=True), c_node.PyNode(names=[PANEL], n0183=True)
    try:
        r = c_node.compare(batches, c, py)  # type: ignore[arg-type]
    finally:
        c.close()
        py.close()
    assert r.mismatches == []
    assert r.counter_mismatches() == []
    cc = r.counters_c
    for k in ("accepted.heading", "accepted.rot", "accepted.stw", "heading.empty", "heading.nan",
              "heading.range", "heading.reference", "heading.status", "rot.nan", "rot.range", "rot.status",
              "stw.empty", "stw.nan", "stw.range", "n0183.checksum", "n0183.no_checksum", "n0183.framing",
              "n0183.talker", "n0183.address", "n0183.too_long", "n0183.fields", "n0183.unread"):
        assert cc.get(k, 0) > 0, k
    assert r.orders > 900 and cc["heading.na"] == 0  # engaged; the NMEA 2000 gyro not read


def test_a_plant_stream_converts_as_the_floats_did(lib: Path) -> None:
    """The plant's own sentences (bus.nmea0183's builders, measured): accepted by both nodes alike."""
    r = random.Random(9)
    lines = []
    for _ in range(3000):
        lines += [nmea0183.hdt(r.uniform(0, 6.283), measured=True), nmea0183.rot(r.uniform(-0.05, 0.05),
                                                                                  measured=True),
                  nmea0183.vhw(r.uniform(0, 12), r.uniform(0, 6.283), measured=True)]
    c, py = c_node.CNode(n0183=True), c_node.PyNode(n0183=True)
    try:
        batches = [lines[i : i + 30] + [(ids.compose(3, 126992, 12, 255), pgns.encode_raw(
            126992, {"sid": 1, "date": 20000, "time": 1000 * (i + 1)}))] for i in range(0, len(lines), 30)]
        res = c_node.compare(batches, c, py)  # type: ignore[arg-type]
    finally:
        c.close()
        py.close()
    assert res.mismatches == [] and res.counter_mismatches() == []
    assert res.counters_c["accepted.heading"] == 3000 and res.counters_c["accepted.stw"] == 3000
