"""NMEA 0183 numbers in integers: the sensor sentences' decimal text to wire units, as the C node does it.

The C node's NMEA 0183 input (`firmware/c/app/ap_n0183.c`) runs these functions statement for statement,
so that the Python HAL and the microcontroller turn a heading, a rate of turn or a speed through the water
into the same wire units bit for bit (no strtod, no floating point, no libm):

* `decimal_e4(text)`: a plain decimal (`[+-]digits[.digits]`, at least one digit, at most 9 before the
  point) to an integer in 1e-4 of its unit (digits after the fourth decimal ignored); "empty" for an empty
  field or text that is not such a number (as `float()` failing was), "nan" for the texts `float()` reads as
  NaN or an infinity (`nan`, `inf`, `infinity`, any case, signed), "range" for more than 9 integer digits.
  A sensor's exponent form (`1e3`) or spaces are not a number here (float() took them).
* `heading_from_e4(m)` (degrees, 0..360 -> 0.0001 rad, 360 wraps to 0), `rot_from_e4(m)` (degrees per
  minute -> 3.125e-8 rad/s, within ±1 rad/s), `stw_from_kn_e4(m)` / `stw_from_kmh_e4(m)` (-> 0.01 m/s,
  0..30 m/s): None out of range. The heading and the rate of turn are m times pi/180 (or pi/(180 60
  3.125e-8 1e4)) as a 62-bit fraction in two 31-bit halves, rounded half up; the speeds are exact
  fractions (463/90000, 1/360) rounded half to even, as Python's round() of the exact value.

Against the floating-point conversions before (`wire.heading_from_deg` ...), every value the plant's
sensors print (two decimals: all headings 0..360, rates of turn within ±1 rad/s, speeds 0..30 m/s in knots
and km/h) converts to the same wire value (tests/firmware/test_c_n0183.py checks them all).
"""

from __future__ import annotations

E4 = 10_000
INT_DIGITS_MAX = 9
#: pi / 180 and pi / (180 * 60 * 1e4 * 3.125e-8) as 62-bit fractions (round(k * 2**62))
HEADING_K62 = 80_489_105_089_745_809
ROT_K62 = 4_292_752_271_453_109_833
HEADING_FULL = 62832
ROT_MAX = 32_000_000
ROT_E4_MAX = 40_000_000  #: |deg/min| * 1e4 beyond which a rate is out of range without a product
STW_MAX = 3000
_NAN_TEXTS = ("nan", "inf", "infinity")


def decimal_e4(s: str) -> int | str:
    """The value of a plain decimal in 1e-4, or the drop reason: "empty", "nan" or "range"."""
    n = len(s)
    if n == 0:
        return "empty"
    i = 0
    neg = False
    if s[0] == "+" or s[0] == "-":
        neg = s[0] == "-"
        i = 1
    if s[i:].lower() in _NAN_TEXTS:
        return "nan"
    ip = 0
    nd = 0  # significant integer digits (leading zeros not counted)
    digits = 0
    while i < n and "0" <= s[i] <= "9":
        d = ord(s[i]) - 48
        if nd > 0 or d != 0:
            nd = nd + 1
        if nd <= INT_DIGITS_MAX:
            ip = ip * 10 + d
        digits = digits + 1
        i = i + 1
    fp = 0
    kept = 0
    if i < n and s[i] == ".":
        i = i + 1
        while i < n and "0" <= s[i] <= "9":
            if kept < 4:
                fp = fp * 10 + (ord(s[i]) - 48)
                kept = kept + 1
            digits = digits + 1
            i = i + 1
    if i != n or digits == 0:
        return "empty"
    if nd > INT_DIGITS_MAX:
        return "range"
    while kept < 4:
        fp = fp * 10
        kept = kept + 1
    v = ip * E4 + fp
    return -v if neg else v


def _mul_k62_round(m: int, k: int) -> int:
    """round(m * k / 2**62), m >= 0 below 2**31, half up: k split in 31-bit halves (64-bit products)."""
    hi = m * (k >> 31)
    lo = m * (k & 0x7FFFFFFF)
    return (hi + (lo >> 31) + (1 << 30)) >> 31


def heading_from_e4(m: int) -> int | None:
    """Degrees (1e-4) 0..360 -> 0.0001 rad true, 0..62831."""
    if m < 0 or m > 360 * E4:
        return None
    raw = _mul_k62_round(m, HEADING_K62)
    return raw - HEADING_FULL if raw >= HEADING_FULL else raw


def rot_from_e4(m: int) -> int | None:
    """Degrees per minute (1e-4; '-' = bow to port) -> 3.125e-8 rad/s within ±1 rad/s."""
    a = -m if m < 0 else m
    if a > ROT_E4_MAX:
        return None
    raw = _mul_k62_round(a, ROT_K62)
    if raw > ROT_MAX:
        return None
    return -raw if m < 0 else raw


def _div_round_even(num: int, den: int) -> int:
    """num / den (num >= 0, den > 0) rounded half to even."""
    q = num // den
    r = num - q * den
    if 2 * r > den or (2 * r == den and (q & 1) == 1):
        q = q + 1
    return q


def stw_from_kn_e4(m: int) -> int | None:
    """Knots (1e-4) -> 0.01 m/s (1852/3600 m/s per knot: 463/90000 of the 1e-4 unit), 0..30 m/s."""
    if m < 0 or m > 600_000:  # 60 kn: beyond STW_MAX before the product
        return None
    raw = _div_round_even(m * 463, 90_000)
    return raw if raw <= STW_MAX else None


def stw_from_kmh_e4(m: int) -> int | None:
    """km/h (1e-4) -> 0.01 m/s (1/360 of the 1e-4 unit), 0..30 m/s."""
    if m < 0 or m > 1_200_000:  # 120 km/h
        return None
    raw = _div_round_even(m, 360)
    return raw if raw <= STW_MAX else None
