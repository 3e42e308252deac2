"""Saturating arithmetic against Python's unbounded integers (hypothesis) and the boundaries."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from firmware.core import fixed as fx

i16 = st.integers(fx.INT16_MIN, fx.INT16_MAX)
i32 = st.integers(fx.INT32_MIN, fx.INT32_MAX)
i64 = st.integers(fx.INT64_MIN, fx.INT64_MAX)
big = st.integers(-(2**70), 2**70)


def clampi(x: int, lo: int, hi: int) -> int:
    return max(lo, min(hi, x))


@given(big)
def test_saturate(x: int) -> None:
    assert fx.sat16(x) == clampi(x, -(2**15), 2**15 - 1)
    assert fx.satu16(x) == clampi(x, 0, 2**16 - 1)
    assert fx.sat32(x) == clampi(x, -(2**31), 2**31 - 1)
    assert fx.sat64(x) == clampi(x, -(2**63), 2**63 - 1)


@given(i16, i16)
def test_add_sub16(a: int, b: int) -> None:
    assert fx.add16(a, b) == clampi(a + b, -(2**15), 2**15 - 1)
    assert fx.sub16(a, b) == clampi(a - b, -(2**15), 2**15 - 1)


@given(i32, i32)
def test_add_sub_mul32(a: int, b: int) -> None:
    assert fx.add32(a, b) == clampi(a + b, -(2**31), 2**31 - 1)
    assert fx.sub32(a, b) == clampi(a - b, -(2**31), 2**31 - 1)
    assert fx.mul32(a, b) == clampi(a * b, -(2**31), 2**31 - 1)


@given(i64, i64)
def test_add_sub_mul64(a: int, b: int) -> None:
    assert fx.add64(a, b) == clampi(a + b, -(2**63), 2**63 - 1)
    assert fx.sub64(a, b) == clampi(a - b, -(2**63), 2**63 - 1)
    assert fx.mul64(a, b) == clampi(a * b, -(2**63), 2**63 - 1)


def _round_half_up(x: int, s: int) -> int:
    """Reference: floor(x / 2**s + 1/2) with exact rationals."""
    from fractions import Fraction

    q = Fraction(x, 2**s) + Fraction(1, 2)
    return q.numerator // q.denominator


@given(st.integers(-(2**62), 2**62), st.integers(0, 62))
def test_rshift_round_is_round_half_up(x: int, s: int) -> None:
    assert fx.rshift_round(x, s) == _round_half_up(x, s)


@given(i32, st.integers(-(2**30) + 1, 2**30 - 1), st.integers(0, 62))
def test_mul_shift32(a: int, m: int, s: int) -> None:
    assert fx.mul_shift32(a, m, s) == clampi(_round_half_up(a * m, s), -(2**31), 2**31 - 1)


@given(i32, st.integers(0, 31))
def test_lshift32(x: int, s: int) -> None:
    assert fx.lshift32(x, s) == clampi(x * 2**s, -(2**31), 2**31 - 1)


@given(i64, st.integers(-(2**40), 2**40))
def test_div_trunc_like_c(a: int, b: int) -> None:
    q = fx.div_trunc(a, b)
    if b == 0:
        assert q == 0
        return
    exact = abs(a) // abs(b)
    assert q == (exact if (a < 0) == (b < 0) else -exact)
    assert abs(q * b) <= abs(a)


def test_boundaries() -> None:
    assert fx.abs32(fx.INT32_MIN) == fx.INT32_MAX
    assert fx.neg32(fx.INT32_MIN) == fx.INT32_MAX
    assert fx.add32(fx.INT32_MAX, 1) == fx.INT32_MAX
    assert fx.sub32(fx.INT32_MIN, 1) == fx.INT32_MIN
    assert fx.add64(fx.INT64_MAX, fx.INT64_MAX) == fx.INT64_MAX
    assert fx.rshift_round(-1, 1) == 0  # tie toward +inf
    assert fx.rshift_round(1, 1) == 1
    assert fx.rshift_round(-3, 1) == -1
    assert fx.rshift_round(fx.INT64_MAX, 1) == 2**62 - 1  # the rounding add saturates, never wraps
    assert fx.div_trunc(-7, 2) == -3  # C, not Python's -4
    assert fx.mul_shift32(fx.INT32_MAX, 2**30 - 1, 0) == fx.INT32_MAX
    assert fx.clamp(5, 0, 3) == 3
