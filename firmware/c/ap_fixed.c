/* The one external copy of ap_fixed.h's helpers that the size-optimised build of the control core calls out
 * of line (C99: an extern declaration beside the header's inline definition makes this unit's definition the
 * external one). In any other build the helpers are static inline in each unit and this unit is empty. */
#include "ap_fixed.h"

#if defined(__GNUC__) && defined(__OPTIMIZE_SIZE__)
#ifndef AP_QADD /* one instruction each on a core with the DSP extension: always inline */
extern int32_t ap_add32(int32_t a, int32_t b);
extern int32_t ap_sub32(int32_t a, int32_t b);
#endif
extern int64_t ap_add64(int64_t a, int64_t b);
extern int64_t ap_rshift_round(int64_t x, int s);
extern int32_t ap_lshift32(int32_t x, int s);
extern int64_t ap_lshift64(int64_t x, int s);
extern int32_t ap_mul_shift32(int32_t a, int32_t m, int s);
extern int64_t ap_isqrt64(int64_t x);
#ifndef AP_QADD
extern int32_t ap_abs32(int32_t x);
#endif
extern int32_t ap_clamp32(int32_t x, int32_t lo, int32_t hi);
extern int64_t ap_clamp64s(int64_t x, int64_t lim);
#endif
