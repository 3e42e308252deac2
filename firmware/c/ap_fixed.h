/* Saturating fixed-point integer arithmetic: the port of firmware/core/fixed.py, function for function.
 *
 * Every helper returns exactly what the Python function returns for arguments in the stated C types
 * (checked by tests/firmware/test_c_fixed.py with random and boundary inputs). No operation here has
 * undefined behaviour on any argument: sums and products that could overflow are checked first (or made
 * in a wider type) and saturate; no signed value is shifted left; a signed right shift is written as a
 * floor that does not depend on the compiler's choice for negative operands (GCC and Clang compile it to
 * one ASR).
 *
 * Rounding rule (the Python core's, everywhere): a right shift by s > 0 rounds half up,
 * (x + 2^(s-1)) >> s with a flooring shift; ties go toward +infinity.
 *
 * Everything is inline (built with -Os, the AP_HELPER functions are out of line, one copy: below):
 * the control step keeps its calls in registers. ap_fixed_export.c gives each function an external symbol
 * for the test harness. -DAP_PORTABLE selects code that relies on
 * nothing beyond C99 (see ap_asr64, ap_mul64). */
#ifndef AP_FIXED_H
#define AP_FIXED_H

#include <stdint.h>

/* Built for size (-Os: the Cortex-M4 core, issue 12's 8 KiB of flash), the helpers declared AP_HELPER (and
 * the core's functions marked AP_SIZE_NOINLINE) stay out of line: one copy each instead of one per use. Any
 * other build (-O2 on the host and on the M4) inlines them as before; the arithmetic is the same either way. */
/* Built for size, the core's units share one copy of each helper that is not inlined: the helpers are C99
 * inline definitions (external linkage) and ap_fixed.c, a unit of the core, holds the external definitions
 * of those that are called out of line (the AP_HELPER ones always; a helper missing there is an undefined
 * symbol at the link, never a silent copy). Any other build keeps them static inline in each unit. */
#if defined(__GNUC__) && defined(__OPTIMIZE_SIZE__)
#define AP_SIZE_NOINLINE __attribute__((noinline))
#define AP_FN inline
/* noinline on an inline definition: every call goes to the one external copy (GCC warns that the two
 * attributes meet; here that is the point) */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wattributes"
#define AP_FIXED_PRAGMA_POP 1
#define AP_HELPER inline __attribute__((noinline))
#else
#define AP_SIZE_NOINLINE
#define AP_FN static inline
#define AP_HELPER static inline
#endif

#define AP_INT16_MIN (-32767 - 1)
#define AP_INT16_MAX 32767
#define AP_UINT16_MAX 65535
#define AP_INT32_MIN (-2147483647L - 1L)
#define AP_INT32_MAX 2147483647L
#define AP_INT64_MIN (-INT64_C(9223372036854775807) - 1)
#define AP_INT64_MAX INT64_C(9223372036854775807)

/* Clamp to int16 / uint16 / int32. */
AP_HELPER int16_t ap_sat16(int64_t x)
{
    return (int16_t)(x > AP_INT16_MAX ? AP_INT16_MAX : (x < AP_INT16_MIN ? AP_INT16_MIN : x));
}

AP_FN uint16_t ap_satu16(int64_t x)
{
    return (uint16_t)(x > AP_UINT16_MAX ? AP_UINT16_MAX : (x < 0 ? 0 : x));
}

AP_FN int32_t ap_sat32(int64_t x)
{
    return (int32_t)(x > AP_INT32_MAX ? AP_INT32_MAX : (x < AP_INT32_MIN ? AP_INT32_MIN : x));
}

AP_FN int16_t ap_add16(int16_t a, int16_t b) { return ap_sat16((int64_t)a + b); }
AP_FN int16_t ap_sub16(int16_t a, int16_t b) { return ap_sat16((int64_t)a - b); }
#if defined(__ARM_FEATURE_DSP) && !defined(AP_PORTABLE)
/* The Cortex-M4's saturating add and subtract (QADD, QSUB: one instruction, exactly sat32(a +- b)) */
#include <arm_acle.h>
#define AP_QADD 1
AP_FN int32_t ap_add32(int32_t a, int32_t b) { return __qadd(a, b); }
AP_FN int32_t ap_sub32(int32_t a, int32_t b) { return __qsub(a, b); }
#else
AP_FN int32_t ap_add32(int32_t a, int32_t b) { return ap_sat32((int64_t)a + b); }
AP_FN int32_t ap_sub32(int32_t a, int32_t b) { return ap_sat32((int64_t)a - b); }
#endif

/* int32 x int32 -> int32, saturated (the product is exact in int64). */
AP_FN int32_t ap_mul32(int32_t a, int32_t b) { return ap_sat32((int64_t)a * b); }

AP_FN int64_t ap_add64(int64_t a, int64_t b)
{
    if (b > 0 && a > AP_INT64_MAX - b) {
        return AP_INT64_MAX;
    }
    if (b < 0 && a < AP_INT64_MIN - b) {
        return AP_INT64_MIN;
    }
    return a + b;
}

AP_FN int64_t ap_sub64(int64_t a, int64_t b)
{
    if (b < 0 && a > AP_INT64_MAX + b) {
        return AP_INT64_MAX;
    }
    if (b > 0 && a < AP_INT64_MIN + b) {
        return AP_INT64_MIN;
    }
    return a - b;
}

/* int64 x int64 -> int64, saturated. */
AP_FN int64_t ap_mul64(int64_t a, int64_t b)
{
#if defined(__GNUC__) && !defined(AP_PORTABLE)
    int64_t p;
    if (__builtin_mul_overflow(a, b, &p)) {
        return ((a < 0) != (b < 0)) ? AP_INT64_MIN : AP_INT64_MAX;
    }
    return p;
#else
    /* Portable: compare magnitudes against the limit of the result's sign. */
    uint64_t ua, ub, lim;
    int neg;
    if (a == 0 || b == 0) {
        return 0;
    }
    neg = (a < 0) != (b < 0);
    ua = a < 0 ? (uint64_t)0 - (uint64_t)a : (uint64_t)a;
    ub = b < 0 ? (uint64_t)0 - (uint64_t)b : (uint64_t)b;
    lim = neg ? (uint64_t)AP_INT64_MAX + 1u : (uint64_t)AP_INT64_MAX;
    if (ua > lim / ub) {
        return neg ? AP_INT64_MIN : AP_INT64_MAX;
    }
    ua *= ub;
    return neg ? (ua == (uint64_t)AP_INT64_MAX + 1u ? AP_INT64_MIN : -(int64_t)ua) : (int64_t)ua;
#endif
}

/* floor(x / 2^s) for s in 0..63. C99 leaves >> of a negative value implementation-defined; every
 * compiler we target (GCC, Clang, IAR, Arm Compiler) documents it as an arithmetic shift, and the
 * typedef below refuses to compile where it is not. Define AP_PORTABLE for a floor that does not rely
 * on it (~x == -x - 1 is exact for the two's complement int64_t), and for the saturating multiplication
 * without GCC's __builtin_mul_overflow; tests/firmware/test_c_fixed.py checks both builds. */
#ifndef AP_PORTABLE
typedef char ap_assert_arithmetic_shift[((-INT64_C(3)) >> 1) == -INT64_C(2) ? 1 : -1];
#endif

AP_FN int64_t ap_asr64(int64_t x, int s)
{
#ifdef AP_PORTABLE
    return x >= 0 ? (x >> s) : ~((~x) >> s);
#else
    return x >> s;
#endif
}

/* x shifted right by s (0..62) with round-half-up; s <= 0 returns x. */
AP_FN int64_t ap_rshift_round(int64_t x, int s)
{
    if (s <= 0) {
        return x;
    }
#ifndef AP_PORTABLE
    {
        /* In 32-bit halves, no 64-bit variable shift: x + 2^(s-1) overflows int64 (the Python core then
         * takes INT64_MAX) only when the high word is INT32_MAX and the half carries into it. */
        uint32_t lo = (uint32_t)x;
        int32_t hi = (int32_t)(x >> 32);
        if (s < 32) {
            uint32_t half = (uint32_t)1 << (s - 1);
            uint32_t l2 = lo + half;
            if (l2 < half) {
                if (hi == AP_INT32_MAX) {
                    return AP_INT64_MAX >> s;
                }
                hi = hi + 1;
            }
            return (int64_t)(((uint64_t)(uint32_t)(hi >> s) << 32) | ((l2 >> s) | ((uint32_t)hi << (32 - s))));
        }
        if (s == 32) { /* hi + the carry of lo + 2^31 */
            return hi == AP_INT32_MAX ? (int64_t)AP_INT32_MAX : (int64_t)(hi + (int32_t)(lo >> 31));
        }
        {
            /* s = 32 + t, t >= 1: floor((x + 2^(31+t)) / 2^(32+t)) = floor((hi + 2^(t-1)) / 2^t), the low
             * word adding less than one before the floor; saturated where hi + 2^(t-1) >= 2^31 */
            int32_t h = (int32_t)1 << (s - 33);
            if (hi > AP_INT32_MAX - h) {
                return AP_INT64_MAX >> s;
            }
            return (int64_t)((hi + h) >> (s - 32));
        }
    }
#else
    return ap_asr64(ap_add64(x, INT64_C(1) << (s - 1)), s);
#endif
}

/* floor(x / 2^s) of an int32, s 0..31 (as ap_asr64). */
AP_FN int32_t ap_asr32(int32_t x, int s)
{
#ifdef AP_PORTABLE
    return x >= 0 ? (x >> s) : ~((~x) >> s);
#else
    return x >> s;
#endif
}

/* rshift_round(x, s) in the type where no saturation can occur, for a constant s >= 1 (inline: a few
 * instructions instead of a call): ap_round32 for an int32 x with x + 2^(s-1) within int32, ap_round64 for
 * |x| <= 2^62 (the callers state the bound). */
AP_FN int32_t ap_round32(int32_t x, int s) { return ap_asr32(x + (1 << (s - 1)), s); }
AP_FN int64_t ap_round64(int64_t x, int s) { return ap_asr64(x + (INT64_C(1) << (s - 1)), s); }

/* x shifted left by s (0..31), saturated to int32 (a product: a negative value is never shifted). */
AP_HELPER int32_t ap_lshift32(int32_t x, int s)
{
    return ap_sat32((int64_t)x * (INT64_C(1) << s));
}

/* x shifted left by s (0..62), saturated to int64. */
AP_HELPER int64_t ap_lshift64(int64_t x, int s)
{
    if (s <= 0) {
        return x;
    }
    if (x > (AP_INT64_MAX >> s)) {
        return AP_INT64_MAX;
    }
    if (x < -(INT64_C(1) << (63 - s))) {
        return AP_INT64_MIN;
    }
    return x * (INT64_C(1) << s);
}

/* a * m * 2^-s rounded half up, saturated to int32; a, m int32, s 0..62 (coefficient = m / 2^s).
 * |a * m| <= 2^62 and the rounding half is at most 2^61: the sum cannot overflow, no check needed. */
AP_FN int32_t ap_mul_shift32(int32_t a, int32_t m, int s)
{
    int64_t p = (int64_t)a * m;
#ifndef AP_PORTABLE
    if (s >= 32) {
        /* |p| <= 2^62: the result is below 2^31 in magnitude (no saturation) and depends only on p's high
         * word h: floor((p + 2^(s-1)) / 2^s) = floor((h + 2^(t-1)) / 2^t) for t = s - 32 >= 1 (the low word
         * adds less than one to the quotient's numerator before the floor), h + (bit 31 of p) for t = 0 */
        int32_t h = (int32_t)(p >> 32);
        int t = s - 32;
        if (t == 0) {
            return h + (int32_t)((uint32_t)p >> 31);
        }
        return (h + (1 << (t - 1))) >> t; /* |h| <= 2^30, t <= 30: the sum fits */
    }
    if (s > 0) {
        /* 1 <= s <= 31: the rounding half added to the low word (its carry into the high word), then the
         * 64-bit shift in 32-bit halves, and the saturation when the high half is not the low's sign */
        uint32_t half = (uint32_t)1 << (s - 1);
        uint32_t lo = (uint32_t)p + half;
        int32_t hi = (int32_t)(p >> 32) + (lo < half ? 1 : 0); /* |high word| <= 2^30 */
        uint32_t r = (lo >> s) | ((uint32_t)hi << (32 - s));
        int32_t rh = hi >> s;
        if (rh != ((int32_t)r >> 31)) {
            return rh < 0 ? AP_INT32_MIN : AP_INT32_MAX;
        }
        return (int32_t)r;
    }
#endif
    if (s > 0) {
        /* floor((p + 2^(s-1)) / 2^s) == floor((floor(p / 2^(s-1)) + 1) / 2), exactly (calmlaw): no 64-bit
         * rounding constant to build at a variable shift (8 instructions less on the Cortex-M4 at -Os) */
        p = ap_asr64(ap_asr64(p, s - 1) + 1, 1);
    }
    return ap_sat32(p);
}

/* Like ap_mul_shift32 but saturated to int64. */
AP_FN int64_t ap_mul_shift64(int64_t a, int64_t m, int s)
{
    return ap_rshift_round(ap_mul64(a, m), s);
}

/* floor(sqrt(x)) of a non-negative int64 (x <= 0 gives 0): the bit-by-bit method, one result bit per
 * round, no division (fixed.isqrt64). */
AP_FN int64_t ap_isqrt64(int64_t x)
{
    int64_t r = 0;
    int64_t b = INT64_C(1) << 62;
    if (x <= 0) {
        return 0;
    }
#if defined(__GNUC__) && !defined(AP_PORTABLE)
    {
        /* The same floor(sqrt(x)), found bit by bit on the result instead: the largest r with r * r <= x
         * (r < 2^32, r * r exact in uint64: one 32 x 32 -> 64 multiplication a round), from the result's
         * highest possible bit ((bits of x - 1) / 2, by count-leading-zeros): at most 31 rounds of a few
         * 32-bit instructions instead of 64-bit additions and shifts. */
        uint64_t ux = (uint64_t)x;
        uint32_t q = 0, bit = (uint32_t)1 << ((63 - __builtin_clzll(ux)) >> 1);
        while (bit != 0) {
            uint32_t c = q | bit;
            if ((uint64_t)c * c <= ux) {
                q = c;
            }
            bit = bit >> 1;
        }
        (void)r;
        (void)b;
        return (int64_t)q;
    }
#endif
    while (b > x) {
        b = b >> 2;
    }
    while (b != 0) {
        if (x >= r + b) {
            x = x - (r + b);
            r = (r >> 1) + b;
        } else {
            r = r >> 1;
        }
        b = b >> 2;
    }
    return r;
}

/* Saturating absolute value and negation: ap_abs32(INT32_MIN) == INT32_MAX. */
#ifdef AP_QADD
AP_FN int32_t ap_abs32(int32_t x) { return x < 0 ? __qsub(0, x) : x; }
AP_FN int32_t ap_neg32(int32_t x) { return __qsub(0, x); }
#else
AP_FN int32_t ap_abs32(int32_t x) { return x < 0 ? ap_sat32(-(int64_t)x) : x; }
AP_FN int32_t ap_neg32(int32_t x) { return ap_sat32(-(int64_t)x); }
#endif

/* Clamp to [lo, hi] (lo <= hi), no narrowing. */
AP_HELPER int32_t ap_clamp32(int32_t x, int32_t lo, int32_t hi)
{
    return x > hi ? hi : (x < lo ? lo : x);
}

/* Clamp to [-lim, lim] (0 <= lim): clamp(x, -lim, lim) with two 64-bit arguments instead of three. */
AP_HELPER int64_t ap_clamp64s(int64_t x, int64_t lim)
{
    return x > lim ? lim : (x < -lim ? -lim : x);
}

AP_HELPER int64_t ap_clamp64(int64_t x, int64_t lo, int64_t hi)
{
    return x > hi ? hi : (x < lo ? lo : x);
}

/* Quotient truncated toward zero (C99's /); b == 0 gives 0; INT64_MIN / -1 saturates to INT64_MAX. */
AP_FN int64_t ap_div_trunc(int64_t a, int64_t b)
{
    if (b == 0) {
        return 0;
    }
    if (a == AP_INT64_MIN && b == -1) {
        return AP_INT64_MAX;
    }
    return a / b;
}

#ifdef AP_FIXED_PRAGMA_POP /* the helpers are defined: attribute warnings as before for the includer */
#pragma GCC diagnostic pop
#undef AP_FIXED_PRAGMA_POP
#endif

#endif
