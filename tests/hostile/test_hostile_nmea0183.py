"""Hostile NMEA 0183 input (property tests): the bus parser, the receiver's gate and the firmware HAL.

Whatever arrives, `parse_line` raises only `NmeaError`, the gate and the HAL never raise, and nothing out of
range, NaN or non-integer reaches the firmware core's `Inputs` (checked by `hil_tests.hostile`).
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus import nmea0183 as n
from hil_tests.hostile import N0183Target, n0183_seeds

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

HOSTILE_NUMBERS = ["nan", "NaN", "inf", "-inf", "Infinity", "1e309", "-0", "0", "360", "360.0001", "-0.0001",
                   "1_000", " 5", "5 ", "0x10", "1e2", "-1", "99999999999", "3.4.5", "", "-", ".", "+1",
                   "1" * 40]
FLAGS = list("ATVMNKSHRLEW") + ["", "AA", "a"]
SEEDS = n0183_seeds()


def _sentence(talker: str, formatter: str, fields: list[str]) -> bytes:
    body = ",".join([talker + formatter, *fields])
    return f"${body}*{n.checksum(body):02X}\r\n".encode("latin-1")


field_text = st.one_of(st.sampled_from(HOSTILE_NUMBERS), st.sampled_from(FLAGS),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr),
                       st.integers(-10**12, 10**12).map(str),
                       st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=6))
checked_sentences = st.builds(
    _sentence,
    st.sampled_from(["HE", "II", "AG", "VW", "GP", "ZZ", "he", "H1"]),
    st.sampled_from(sorted(n.PROJECT_SENTENCES) + ["HDG", "HDM", "XYZ", "STK"]),
    st.lists(field_text, max_size=20),
)


@SETTINGS
@given(st.binary(max_size=120))
def test_arbitrary_bytes_never_crash_and_never_reach_the_core_out_of_range(data):
    target = N0183Target()
    assert target(data) == []


@SETTINGS
@given(checked_sentences)
def test_checksummed_sentences_with_hostile_fields(line):
    # a correct checksum gets a sentence past the framing: its fields must then be validated
    target = N0183Target()
    assert target(line) == []


@SETTINGS
@given(st.sampled_from(SEEDS), st.data())
def test_one_character_changed_in_the_body_is_rejected(seed, data):
    line = seed.decode()
    star = line.index("*")
    i = data.draw(st.integers(1, star - 1))
    c = data.draw(st.characters(min_codepoint=32, max_codepoint=126).filter(lambda ch: ch != line[i]))
    mutated = line[:i] + c + line[i + 1 :]
    try:
        n.parse_line(mutated, talkers=None)
    except n.NmeaError:
        return
    raise AssertionError(f"{mutated!r} (from {line!r}) accepted")


@SETTINGS
@given(st.lists(st.one_of(st.sampled_from(SEEDS), st.binary(max_size=90), checked_sentences), max_size=30))
def test_gate_counts_every_line(lines):
    gate = n.SentenceGate(sentences=None, talkers=None, clock=lambda: 0.0)
    for line in lines:
        gate.feed(line)
    assert gate.counters["accepted"] + gate.dropped == len(lines)


@SETTINGS
@given(st.floats(0.0, 2 * math.pi, exclude_max=True))
def test_heading_round_trip_through_parser_and_hal(heading):
    line = n.hdt(heading)
    s = n.parse_line(line)
    deg = float(s.data[0])
    assert abs((deg - math.degrees(heading) + 180.0) % 360.0 - 180.0) <= 0.005 + 1e-9
    target = N0183Target()
    assert target(line.encode()) == []
    latch = target.latch
    assert latch.accepted["heading"] == 1
    # 0.01 degree on the wire: within 2 units of 0.0001 rad (mod 2 pi)
    expect = round(heading * 1e4) % 62832
    assert min(abs(latch.heading - expect), 62832 - abs(latch.heading - expect)) <= 2
