/* firmware/core/trial.py: the TRIAL mode, the sea-trial rudder pattern (a PRBS of the rudder, then a relay)
 * for the identification. A unit of the control core (ap_core_int.h). */
#include "ap_core_int.h"


static int8_t trial_lfsr(ap_state_t *st)
{
    uint8_t lf = st->tlf;
    uint8_t b = (uint8_t)(((lf >> 6) ^ (lf >> 5)) & 1u);
    st->tlf = (uint8_t)(((unsigned)lf << 1 | b) & 127u);
    return b != 0 ? 1 : -1;
}

AP_NOINLINE void trial_start(const ap_config_t *cfg, ap_state_t *st, int32_t arg)
{
    int32_t lim = st->rudder_limit;
    int32_t amp = arg;
    if (amp < 0) { /* the two-level PRBS: |arg| (clamp(arg, -MAX, MAX) negated, no overflow) */
        amp = amp < -AP_TRIAL_AMP_MAX ? AP_TRIAL_AMP_MAX : -amp;
    }
    if (amp == 0) {
        amp = AP_TRIAL_AMP;
    }
    amp = ap_clamp32(amp, AP_TRIAL_AMP_MIN, AP_TRIAL_AMP_MAX);
    st->mode = AP_MODE_TRIAL;
    st->tph = AP_TRIAL_PRBS;
    st->tcnt = 0;
    st->tbit = 0;
    st->tamp = (int16_t)(arg < 0 ? -amp : amp); /* the two-level PRBS: negative (the flag) */
    /* div_trunc(1000, ts_ms) in 32 bits (both non-negative; 0 for ts_ms = 0 as div_trunc): no 64-bit call */
    st->tsec = (uint16_t)ap_clamp32(cfg->ts_ms != 0u ? 1000 / (int32_t)cfg->ts_ms : 0, 1, 1000);
    /* sat16(rshift_round(integ, ISHIFT + FINE_SHIFT)): |integ| <= FINE(rudder_max) << ISHIFT < 2^43 (always clamped
     * so), the rounded value within int16 already */
    st->tbias = (int16_t)ap_clamp32((int32_t)ap_round64(st->integ, AP_ISHIFT + AP_FINE_SHIFT), -lim, lim);
    st->thdg = st->heading;
    st->tlf = AP_TRIAL_SEED;
    st->tsg = trial_lfsr(st);
}

void trial_abort(ap_state_t *st)
{
    if (st->tph != AP_TRIAL_END) {
        st->tph = AP_TRIAL_END;
        st->tcnt = 0;
    }
}

/* held heading - heading (fine) for the outputs; the pattern's order in st->order and st->u */
int32_t trial_step(ap_state_t *st, int heading_ok)
{
    int32_t e = 0, lim = st->rudder_limit, amp = 0, bound;
    int32_t tsec = st->tsec;
    if (heading_ok == 0) {
        trial_abort(st);
    }
    st->tcnt = count_up(st->tcnt);
    if (heading_ok != 0) {
        e = diff_fine(FINE(st->heading), FINE(st->thdg));
    }
    if (st->tph == AP_TRIAL_PRBS && st->tcnt >= AP_TRIAL_HOLD_S * tsec) {
        st->tcnt = 0;
        st->tbit = (uint8_t)(st->tbit + 1);
        if (st->tbit >= AP_TRIAL_BITS) {
            st->tph = AP_TRIAL_RELAY;
            st->tbit = 0;
            st->tsg = e > 0 ? -1 : 1;
        } else {
            st->tsg = trial_lfsr(st);
        }
    }
    if (st->tph == AP_TRIAL_PRBS) {
        amp = st->tamp;
        if (amp < 0) { /* the two-level PRBS: the LFSR's level bit */
            amp = -amp;
            if ((st->tlf & AP_TRIAL_LEVEL_BIT) != 0u) {
                amp *= AP_TRIAL_LEVEL2;
            }
        }
        bound = FINE(AP_TRIAL_BOUND);
        if (st->tsg > 0 && e > bound) {
            st->tsg = -1;
        } else if (st->tsg < 0 && e < -bound) {
            st->tsg = 1;
        }
    } else if (st->tph == AP_TRIAL_RELAY) {
        amp = AP_TRIAL_RELAY_AMP;
        bound = FINE(AP_TRIAL_RELAY_BOUND);
        if ((st->tsg > 0 && e > bound) || (st->tsg < 0 && e < -bound)) {
            st->tsg = (int8_t)-st->tsg;
            st->tbit = (uint8_t)(st->tbit + 1);
        }
        if (st->tbit >= AP_TRIAL_SWITCHES || st->tcnt >= AP_TRIAL_RELAY_S * tsec) {
            trial_abort(st);
        }
    }
    if (st->tph == AP_TRIAL_END) {
        st->order = 0;
        if (st->tcnt >= AP_TRIAL_END_S * tsec) {
            st->mode = AP_MODE_STANDBY;
            st->tph = AP_TRIAL_NONE;
            st->tcnt = 0;
        }
    } else {
        /* |tbias| <= lim, |amp| <= 3 * 873: the sum fits int32 */
        st->order = (int16_t)ap_clamp32(st->tbias + st->tsg * amp, -lim, lim);
    }
    st->u = FINE(st->order);
    return -e;
}

