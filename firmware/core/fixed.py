"""Saturating fixed-point integer arithmetic: the only arithmetic the core uses.

Python integers never overflow, so every width is explicit here: each helper computes the exact result with
unbounded integers and then saturates (clamps) it to the stated range, which is what the C port does with
wider intermediates (int32 x int32 products in int64; int64 sums checked before they overflow).

Rounding rule (one rule, everywhere): a right shift by ``s > 0`` rounds half up, i.e.
``(x + 2**(s-1)) >> s`` with an arithmetic (flooring) shift. Python's ``>>`` floors like an arithmetic shift
right (ASR) on two's complement, so ``-3 >> 1 == -2`` in both languages (C: ``>>`` on a negative signed value
is implementation-defined, but every compiler we target emits ASR; the C port asserts it). Ties round toward
+infinity: ``rshift_round(-1, 1) == 0``, ``rshift_round(1, 1) == 1``.

The only division is :func:`div_trunc`, which truncates toward zero like C on integers (Python's ``//``
floors, so ``-7 // 2 == -4`` but C gives ``-3``). The core never divides on its hot path.
"""

from __future__ import annotations

INT16_MIN = -32768
INT16_MAX = 32767
UINT16_MAX = 65535
INT32_MIN = -2147483648
INT32_MAX = 2147483647
INT64_MIN = -9223372036854775808
INT64_MAX = 9223372036854775807


def sat16(x: int) -> int:
    """Clamp to int16."""
    if x > INT16_MAX:
        return INT16_MAX
    if x < INT16_MIN:
        return INT16_MIN
    return x


def satu16(x: int) -> int:
    """Clamp to uint16."""
    if x > UINT16_MAX:
        return UINT16_MAX
    if x < 0:
        return 0
    return x


def sat32(x: int) -> int:
    """Clamp to int32."""
    if x > INT32_MAX:
        return INT32_MAX
    if x < INT32_MIN:
        return INT32_MIN
    return x


def sat64(x: int) -> int:
    """Clamp to int64."""
    if x > INT64_MAX:
        return INT64_MAX
    if x < INT64_MIN:
        return INT64_MIN
    return x


def add16(a: int, b: int) -> int:
    return sat16(a + b)


def sub16(a: int, b: int) -> int:
    return sat16(a - b)


def add32(a: int, b: int) -> int:
    x = a + b
    if x > INT32_MAX:
        return INT32_MAX
    if x < INT32_MIN:
        return INT32_MIN
    return x


def sub32(a: int, b: int) -> int:
    x = a - b
    if x > INT32_MAX:
        return INT32_MAX
    if x < INT32_MIN:
        return INT32_MIN
    return x


def mul32(a: int, b: int) -> int:
    """int32 x int32 -> int32, saturated (C: int64 product, then clamp)."""
    return sat32(a * b)


def add64(a: int, b: int) -> int:
    return sat64(a + b)


def sub64(a: int, b: int) -> int:
    return sat64(a - b)


def mul64(a: int, b: int) -> int:
    """int64 x int64 -> int64, saturated (C: __int128 or an overflow check)."""
    return sat64(a * b)


def rshift_round(x: int, s: int) -> int:
    """int64 ``x`` shifted right by ``s`` (0..62) with round-half-up; the result fits int64."""
    if s <= 0:
        return x
    y = x + (1 << (s - 1))  # x >= INT64_MIN and the term is positive: only the top can overflow
    if y > INT64_MAX:
        y = INT64_MAX
    return y >> s


def lshift32(x: int, s: int) -> int:
    """int32 ``x`` shifted left by ``s`` (0..31), saturated to int32."""
    return sat32(x << s)


def lshift64(x: int, s: int) -> int:
    """int64 ``x`` shifted left by ``s`` (0..62), saturated to int64."""
    return sat64(x << s)


def mul_shift32(a: int, m: int, s: int) -> int:
    """``a * m * 2**-s`` rounded half up, saturated to int32.

    ``a`` and ``m`` are int32, the product is exact in int64, ``s`` is 0..62. Every gain is applied so:
    a coefficient is a mantissa ``m`` and a shift ``s`` (value = m / 2**s). |a * m| <= 2**62 and the
    rounding term is at most 2**61, so the sum cannot overflow int64: no int64 saturation is needed.
    """
    x = a * m
    if s > 0:
        x = (x + (1 << (s - 1))) >> s
    if x > INT32_MAX:
        return INT32_MAX
    if x < INT32_MIN:
        return INT32_MIN
    return x


def mul_shift64(a: int, m: int, s: int) -> int:
    """Like :func:`mul_shift32` but the result saturates to int64 (``a`` int64 below 2**32 in magnitude)."""
    x = a * m
    if x > INT64_MAX:
        x = INT64_MAX
    elif x < INT64_MIN:
        x = INT64_MIN
    return rshift_round(x, s)


def abs32(x: int) -> int:
    """Saturating absolute value: ``abs32(INT32_MIN) == INT32_MAX``."""
    if x < 0:
        return sat32(-x)
    return x


def neg32(x: int) -> int:
    return sat32(-x)


def clamp(x: int, lo: int, hi: int) -> int:
    """Clamp ``x`` to ``[lo, hi]`` (``lo <= hi``); no narrowing."""
    if x > hi:
        return hi
    if x < lo:
        return lo
    return x


def div_trunc(a: int, b: int) -> int:
    """Integer quotient truncated toward zero, as C's ``/`` (``b != 0``; ``b == 0`` gives 0, never a trap).

    Saturates to int64. (The planned law divides once per tick, positive int32 operands: C uses its 32-bit /.)
    """
    if b == 0:
        return 0
    q = abs(a) // abs(b)  # both operands non-negative: floor == truncation
    if (a < 0) != (b < 0):
        q = -q
    return sat64(q)


def isqrt64(x: int) -> int:
    """Integer square root, floor(sqrt(x)), of a non-negative int64 (``x <= 0`` gives 0); at most 32 rounds.

    The bit-by-bit method (one result bit per round, no division): the same rounds in C (``ap_isqrt64``).
    """
    if x <= 0:
        return 0
    r = 0
    b = 1 << 62
    while b > x:
        b = b >> 2
    while b != 0:
        if x >= r + b:
            x = x - (r + b)
            r = (r >> 1) + b
        else:
            r = r >> 1
        b = b >> 2
    return r
