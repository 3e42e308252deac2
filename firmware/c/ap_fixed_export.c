/* External symbols for the static inline helpers of ap_fixed.h, for the ctypes test harness
 * (tests/firmware/test_c_fixed.py). Not part of the control core. */
#include "ap_fixed.h"

#define EXPORT1(ret, name, t1) \
    ret ap_x_##name(t1 a);     \
    ret ap_x_##name(t1 a) { return ap_##name(a); }
#define EXPORT2(ret, name, t1, t2) \
    ret ap_x_##name(t1 a, t2 b);   \
    ret ap_x_##name(t1 a, t2 b) { return ap_##name(a, b); }
#define EXPORT3(ret, name, t1, t2, t3) \
    ret ap_x_##name(t1 a, t2 b, t3 c); \
    ret ap_x_##name(t1 a, t2 b, t3 c) { return ap_##name(a, b, c); }

EXPORT1(int16_t, sat16, int64_t)
EXPORT1(uint16_t, satu16, int64_t)
EXPORT1(int32_t, sat32, int64_t)
EXPORT2(int16_t, add16, int16_t, int16_t)
EXPORT2(int16_t, sub16, int16_t, int16_t)
EXPORT2(int32_t, add32, int32_t, int32_t)
EXPORT2(int32_t, sub32, int32_t, int32_t)
EXPORT2(int32_t, mul32, int32_t, int32_t)
EXPORT2(int64_t, add64, int64_t, int64_t)
EXPORT2(int64_t, sub64, int64_t, int64_t)
EXPORT2(int64_t, mul64, int64_t, int64_t)
EXPORT2(int64_t, rshift_round, int64_t, int)
EXPORT2(int32_t, lshift32, int32_t, int)
EXPORT2(int64_t, lshift64, int64_t, int)
EXPORT3(int32_t, mul_shift32, int32_t, int32_t, int)
EXPORT3(int64_t, mul_shift64, int64_t, int64_t, int)
EXPORT1(int32_t, abs32, int32_t)
EXPORT1(int32_t, neg32, int32_t)
EXPORT3(int32_t, clamp32, int32_t, int32_t, int32_t)
EXPORT3(int64_t, clamp64, int64_t, int64_t, int64_t)
EXPORT2(int64_t, div_trunc, int64_t, int64_t)
EXPORT1(int64_t, isqrt64, int64_t)
EXPORT2(int32_t, round32, int32_t, int)
EXPORT2(int64_t, clamp64s, int64_t, int64_t)
EXPORT2(int64_t, round64, int64_t, int)
