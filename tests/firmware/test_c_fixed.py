"""The C port's fixed-point helpers (firmware/c/ap_fixed.h) against firmware/core/fixed.py.

Random arguments over each C argument type plus every boundary, through ctypes; each C helper must
return exactly what the Python one returns."""

from __future__ import annotations

import ctypes
import random
import shutil
from collections.abc import Sequence

import pytest

from firmware.core import fixed

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

I16 = (-(1 << 15), (1 << 15) - 1)
I32 = (-(1 << 31), (1 << 31) - 1)
I64 = (-(1 << 63), (1 << 63) - 1)
C = {16: ctypes.c_int16, 32: ctypes.c_int32, 64: ctypes.c_int64, "u16": ctypes.c_uint16, "int": ctypes.c_int}


@pytest.fixture(scope="module", params=["builtin", "portable"])
def lib(request: pytest.FixtureRequest) -> ctypes.CDLL:
    """The helpers as built by default (GCC builtins, arithmetic >>) and with -DAP_PORTABLE."""
    from firmware.c import harness

    if request.param == "builtin":
        return harness.load().lib
    harness.make("lib-portable")
    return ctypes.CDLL(str(harness.LIB_PATH.with_name("libapcore_portable.so")))


def edge_ints(lo: int, hi: int, rng: random.Random, n: int) -> list[int]:
    """Boundaries, small values, powers of two around the range, and uniform / log-uniform draws."""
    vals = {lo, lo + 1, hi - 1, hi, 0, 1, -1, 2, -2}
    for k in range(hi.bit_length() + 1):
        for v in (1 << k, (1 << k) - 1, -(1 << k), -(1 << k) + 1):
            if lo <= v <= hi:
                vals.add(v)
    out = sorted(vals)
    for _ in range(n):
        if rng.random() < 0.5:
            out.append(rng.randint(lo, hi))
        else:
            b = rng.randint(0, hi.bit_length())
            v = rng.randint(-(1 << b), 1 << b)
            out.append(max(lo, min(hi, v)))
    return out


def check(lib: ctypes.CDLL, name: str, ret: object, argtypes: list[object],
          argsets: Sequence[Sequence[int]], py: object = None) -> None:
    fn = getattr(lib, f"ap_x_{name}")
    fn.restype = ret
    fn.argtypes = argtypes
    ref = py if py is not None else getattr(fixed, name)
    bad = [(args, fn(*args), ref(*args)) for args in argsets if fn(*args) != ref(*args)]  # type: ignore[operator]
    assert not bad, f"{name}: {len(bad)} of {len(argsets)} differ, first {bad[:3]}"


RNG_N = 3000


def pairs(a: list[int], b: list[int], rng: random.Random) -> list[tuple[int, int]]:
    out = [(x, y) for x in a[:40] for y in b[:40]]
    out += [(rng.choice(a), rng.choice(b)) for _ in range(RNG_N)]
    return out


def test_saturations(lib: ctypes.CDLL) -> None:
    rng = random.Random(7)
    xs = [(x,) for x in edge_ints(*I64, rng, RNG_N)]
    check(lib, "sat16", C[16], [C[64]], xs)
    check(lib, "satu16", C["u16"], [C[64]], xs)
    check(lib, "sat32", C[32], [C[64]], xs)


def test_add_sub_mul(lib: ctypes.CDLL) -> None:
    rng = random.Random(8)
    a16 = edge_ints(*I16, rng, 500)
    a32 = edge_ints(*I32, rng, 1000)
    a64 = edge_ints(*I64, rng, 1000)
    for name in ("add16", "sub16"):
        check(lib, name, C[16], [C[16], C[16]], pairs(a16, a16, rng))
    for name in ("add32", "sub32", "mul32"):
        check(lib, name, C[32], [C[32], C[32]], pairs(a32, a32, rng))
    for name in ("add64", "sub64", "mul64"):
        check(lib, name, C[64], [C[64], C[64]], pairs(a64, a64, rng))


def test_shifts(lib: ctypes.CDLL) -> None:
    rng = random.Random(9)
    a32 = edge_ints(*I32, rng, 1000)
    a64 = edge_ints(*I64, rng, 1000)
    s62 = list(range(0, 63))
    s31 = list(range(0, 32))
    check(lib, "rshift_round", C[64], [C[64], C["int"]], pairs(a64, s62, rng) + [(5, -1), (-5, -3)])
    check(lib, "lshift32", C[32], [C[32], C["int"]], pairs(a32, s31, rng))
    check(lib, "lshift64", C[64], [C[64], C["int"]], pairs(a64, s62, rng))
    # ties round toward +infinity, as fixed.py documents
    fn = lib.ap_x_rshift_round
    assert (fn(-1, 1), fn(1, 1), fn(-3, 1), fn(3, 1)) == (0, 1, -1, 2)


def test_mul_shift(lib: ctypes.CDLL) -> None:
    rng = random.Random(10)
    a32 = edge_ints(*I32, rng, 800)
    small64 = edge_ints(-(1 << 32) + 1, (1 << 32) - 1, rng, 800)
    trip32 = [(rng.choice(a32), rng.choice(a32), rng.randint(0, 62)) for _ in range(RNG_N * 2)]
    trip32 += [(a, m, s) for a in a32[:20] for m in a32[:20] for s in (0, 1, 15, 31, 32, 33, 61, 62)]
    check(lib, "mul_shift32", C[32], [C[32], C[32], C["int"]], trip32)
    trip64 = [(rng.choice(small64), rng.choice(a32), rng.randint(0, 62)) for _ in range(RNG_N * 2)]
    check(lib, "mul_shift64", C[64], [C[64], C[64], C["int"]], trip64)


def test_abs_neg_clamp_div(lib: ctypes.CDLL) -> None:
    rng = random.Random(11)
    a32 = edge_ints(*I32, rng, 1000)
    a64 = edge_ints(*I64, rng, 1000)
    check(lib, "abs32", C[32], [C[32]], [(x,) for x in a32])
    check(lib, "neg32", C[32], [C[32]], [(x,) for x in a32])
    tri = []
    for _ in range(RNG_N):
        lo, hi = sorted((rng.choice(a32), rng.choice(a32)))
        tri.append((rng.choice(a32), lo, hi))
    check(lib, "clamp32", C[32], [C[32]] * 3, tri, py=fixed.clamp)
    tri64 = []
    for _ in range(RNG_N):
        lo, hi = sorted((rng.choice(a64), rng.choice(a64)))
        tri64.append((rng.choice(a64), lo, hi))
    check(lib, "clamp64", C[64], [C[64]] * 3, tri64, py=fixed.clamp)
    check(lib, "div_trunc", C[64], [C[64], C[64]],
          pairs(a64, a64, rng) + [(-7, 2), (7, -2), (-(1 << 63), -1), (5, 0)])


def test_isqrt64(lib: ctypes.CDLL) -> None:
    """ap_isqrt64 (the M4's multiply-and-compare rounds; the portable build's 64-bit bit-by-bit rounds) is
    floor(sqrt(x)) of fixed.isqrt64 over the whole int64 range, squares and their neighbours included."""
    import math

    rng = random.Random(13)
    xs = edge_ints(*I64, rng, 3000)
    for k in range(32):
        r = rng.randint(0, (1 << 31) + (1 << 30))
        xs += [r * r - 1, r * r, r * r + 1, (1 << (2 * k)) - 1, 1 << (2 * k), (1 << (2 * k + 1)) - 1]
    xs = [x for x in xs if I64[0] <= x <= I64[1]]
    assert all(fixed.isqrt64(x) == (math.isqrt(x) if x > 0 else 0) for x in xs)
    check(lib, "isqrt64", C[64], [C[64]], [(x,) for x in xs])


def test_round_and_symmetric_clamp(lib: ctypes.CDLL) -> None:
    """ap_round32 / ap_round64 are rshift_round within their stated domains (x + 2^(s-1) within int32;
    |x| <= 2^62), ap_clamp64s(x, lim) is clamp(x, -lim, lim) for 0 <= lim."""
    rng = random.Random(17)
    a32 = edge_ints(*I32, rng, 1000)
    a64 = [x for x in edge_ints(*I64, rng, 1000) if abs(x) <= 1 << 62]
    r32 = [(x, s) for x in a32 for s in (1, 3, 8, 12, 16, 30) if x + (1 << (s - 1)) <= I32[1]]
    check(lib, "round32", C[32], [C[32], C["int"]], r32, py=fixed.rshift_round)
    r64 = [(x, s) for x in a64[::3] for s in (1, 3, 8, 12, 16, 28, 40, 62)]
    check(lib, "round64", C[64], [C[64], C["int"]], r64, py=fixed.rshift_round)
    lims = [x for x in a64 if x >= 0]
    pairs64 = [(rng.choice(edge_ints(*I64, rng, 0)), rng.choice(lims)) for _ in range(RNG_N)]
    check(lib, "clamp64s", C[64], [C[64], C[64]], pairs64, py=lambda x, lim: fixed.clamp(x, -lim, lim))
