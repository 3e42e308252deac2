/* firmware/core/angle.py: headings in wire and fine units, the Q14 sine (a unit of the control core:
 * ap_core_int.h). */
#include "ap_core_int.h"


int32_t norm_wire(int32_t h)
{
    if (h >= AP_HEADING_FULL) {
        return h - AP_HEADING_FULL;
    }
    if (h < 0) {
        return h + AP_HEADING_FULL;
    }
    return h;
}

/* Fine headings (ramp, prefilter, heading << FINE_SHIFT) stay in 0..FULL_FINE-1 < 2^28 by construction,
 * and a step or a correction is below half a turn: these sums and differences fit int32. */
int32_t norm_fine(int32_t x)
{
    if (x >= AP_FULL_FINE) {
        return x - AP_FULL_FINE;
    }
    if (x < 0) {
        return x + AP_FULL_FINE;
    }
    return x;
}

int32_t diff_fine(int32_t a, int32_t b)
{
    int32_t d = a - b;
    if (d > AP_HALF_FINE) {
        return d - AP_FULL_FINE;
    }
    if (d <= -AP_HALF_FINE) {
        return d + AP_FULL_FINE;
    }
    return d;
}

uint16_t fine_to_wire(int32_t x)
{
    /* x in 0..FULL_FINE-1: the rounded value is 0..HEADING_FULL, norm_wire brings it to a uint16 */
    return (uint16_t)norm_wire(ap_round32(x, AP_FINE_SHIFT));
}

/* sin over a quarter turn in 64 steps, Q14 (angle.SIN_Q14) */
static const int16_t sin_q14_table[65] = {
    0, 402, 804, 1205, 1606, 2006, 2404, 2801, 3196, 3590, 3981, 4370, 4756,
    5139, 5520, 5897, 6270, 6639, 7005, 7366, 7723, 8076, 8423, 8765, 9102, 9434,
    9760, 10080, 10394, 10702, 11003, 11297, 11585, 11866, 12140, 12406, 12665, 12916, 13160,
    13395, 13623, 13842, 14053, 14256, 14449, 14635, 14811, 14978, 15137, 15286, 15426, 15557,
    15679, 15791, 15893, 15986, 16069, 16143, 16207, 16261, 16305, 16340, 16364, 16379, 16384,
};

/* sin of y (0..16384 = a quarter turn), Q14, linear between the table's points (angle._quarter_sin) */
static int32_t quarter_sin(int32_t y)
{
    int32_t i = y >> 8;
    int32_t f = y & 255;
    int32_t t = sin_q14_table[i];
    if (f == 0) {
        return t;
    }
    return t + ap_round32((sin_q14_table[i + 1] - t) * f, 8); /* |difference| < 2^9, f < 2^8 */
}

/* sin of the phase ph (0..65535 = one turn), Q14 (angle.sin_q14) */
int32_t sin_q14(int32_t ph)
{
    int32_t q = (ph >> 14) & 3;
    int32_t x = ph & 16383;
    if (q == 0) {
        return quarter_sin(x);
    }
    if (q == 1) {
        return quarter_sin(16384 - x);
    }
    if (q == 2) {
        return -quarter_sin(x);
    }
    return -quarter_sin(16384 - x);
}

/* a wire heading (0..HEADING_FULL-1) as a phase, 2^16 per turn (angle.heading_phase) */
int32_t heading_phase(int32_t h) { return ap_mul_shift32(h, AP_PHASE_M, AP_PHASE_S) & 65535; }

