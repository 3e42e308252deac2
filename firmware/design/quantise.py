"""Quantisation: the fixed-point format of every quantity, and coefficients as mantissa + shift.

A coefficient c is stored as an int32 mantissa m and a right shift s (0..62), c ~ m / 2**s, with |m|
normalised into [2**29, 2**30) (so the relative quantisation error is below 2**-30 ~ 1e-9, and an int32 x
mantissa product stays below 2**61 in int64). Values too small for s = 62 keep a smaller mantissa (reported).
"""

from __future__ import annotations

MANT_BITS = 30
SHIFT_MAX = 62

# quantity, storage, scaling, range: the Q-format table (docs/firmware.md prints this)
FORMATS: tuple[tuple[str, str, str, str], ...] = (
    ("heading, heading to steer, setpoint (I/O)", "uint16", "0.0001 rad", "0..62831 (turn = 62832)"),
    ("rudder order, feedback, limit (I/O)", "int16", "0.0001 rad", "+-32767 (+-3.28 rad)"),
    ("rate of turn (I/O)", "int32", "3.125e-8 rad/s", "+-67 rad/s"),
    ("speed through water (I/O)", "uint16", "0.01 m/s", "0..655.35 m/s"),
    ("heading ramp, prefilter state, error e (core)", "int32", "0.0001/4096 rad (fine)", "0..257359871"),
    ("controller output u, P, D terms (core)", "int32", "fine", "+-2**31 (saturated)"),
    ("error derivative ed (core)", "int32", "fine per s", "+-2**31 (saturated)"),
    ("integrator I (core)", "int64", "fine / 65536", "clamped to +-rudder limit"),
    ("gain and filter coefficients", "int32 m + shift s", "m / 2**s", "|m| in [2**29, 2**30)"),
    ("products, sums before narrowing", "int64", "-", "saturated"),
    ("ages, counters, dwell, delays", "int32", "ticks", "saturating"),
    ("speed thresholds, hysteresis", "int32", "0.01 m/s", "0..65535"),
)


def to_mant_shift(value: float) -> tuple[int, int]:
    """(m, s) with m / 2**s ~ value, |m| < 2**MANT_BITS, s in 0..SHIFT_MAX (largest s that fits)."""
    if value == 0.0:
        return 0, 0
    lim = 1 << MANT_BITS
    if abs(value) >= lim:
        raise ValueError(f"coefficient {value} too large for the mantissa + shift format")
    s = 0
    while s < SHIFT_MAX and abs(value) * 2.0 ** (s + 1) < lim:
        s += 1
    m = round(value * 2.0**s)
    while abs(m) >= lim:  # rounding carried over
        s -= 1
        m = round(value * 2.0**s)
    return int(m), s


def from_mant_shift(m: int, s: int) -> float:
    return m / 2.0**s


def quant_error(value: float) -> tuple[int, int, float, float]:
    """(m, s, absolute error, relative error) of one coefficient."""
    m, s = to_mant_shift(value)
    q = from_mant_shift(m, s)
    err = q - value
    rel = abs(err / value) if value != 0 else 0.0
    return m, s, err, rel
