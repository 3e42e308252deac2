/* The autopilot firmware core: a line-by-line port of firmware/core/ (angle.py, bank.py, pid.py,
 * autopilot.py), bit-exact with it (firmware/c/run-equivalence checks it on the host and on a Cortex-M4).
 *
 * Where the Python core computes with unbounded integers, the C port computes in a type wide enough for
 * the exact value (int64_t) and narrows only where the Python core saturates or where the value is known
 * to fit (comments say why). Integer only, no division on the tick's path except in the two command
 * conversions the Python core also divides in (div_trunc), no loops over data (but the reset's zeroing of the
 * state record), no globals. */
#include "ap_core.h"

#include "ap_fixed.h"

/* The two command conversions divide (64-bit): kept out of line, once each. */
#if defined(__GNUC__)
#define AP_NOINLINE __attribute__((noinline))
#else
#define AP_NOINLINE
#endif

#define FINE(x) ((int32_t)(x) * (1 << AP_FINE_SHIFT)) /* wire -> fine (|x| <= 2^16: fits int32) */

const ap_config_t ap_config_default_table = AP_CONFIG_DEFAULT_INIT;

void ap_config_default(ap_config_t *cfg) { *cfg = ap_config_default_table; }

/* ---- firmware/core/angle.py ---------------------------------------------------------------------- */

static int32_t norm_wire(int32_t h)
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
static int32_t norm_fine(int32_t x)
{
    if (x >= AP_FULL_FINE) {
        return x - AP_FULL_FINE;
    }
    if (x < 0) {
        return x + AP_FULL_FINE;
    }
    return x;
}

static int32_t diff_fine(int32_t a, int32_t b)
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

static uint16_t fine_to_wire(int32_t x)
{
    /* x in 0..FULL_FINE-1: the rounded value is 0..HEADING_FULL, norm_wire brings it to a uint16 */
    return (uint16_t)norm_wire((int32_t)ap_rshift_round(x, AP_FINE_SHIFT));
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
    return t + (int32_t)ap_rshift_round((int64_t)(sin_q14_table[i + 1] - t) * f, 8);
}

/* sin of the phase ph (0..65535 = one turn), Q14 (angle.sin_q14) */
static int32_t sin_q14(int32_t ph)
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
static int32_t heading_phase(int32_t h) { return ap_mul_shift32(h, AP_PHASE_M, AP_PHASE_S) & 65535; }

/* ---- firmware/core/bank.py ----------------------------------------------------------------------- */

static int32_t indicated_point(const ap_config_t *cfg, int32_t cur, int32_t stw, int32_t hyst)
{
    int32_t i = cur;
    int32_t n = 0;
    while (n < AP_MAX_POINTS && i < (int32_t)cfg->n_points - 1 &&
           stw > (int32_t)cfg->thr[i] + hyst) {
        i = i + 1;
        n = n + 1;
    }
    n = 0;
    while (n < AP_MAX_POINTS && i > 0 && stw <= (int32_t)cfg->thr[i - 1] - hyst) {
        i = i - 1;
        n = n + 1;
    }
    return i;
}

/* ---- firmware/core/pid.py ------------------------------------------------------------------------ */

/* add32(a, b) of the Python core where b is an int64 value (rshift_round of the integrator): the exact
 * sum, saturated to int32 (saturating first to int64 changes nothing: |a| < 2^31). */
static int32_t add32_64(int32_t a, int64_t b) { return ap_sat32(ap_add64(a, b)); }

static void pid_derivative(const ap_config_t *cfg, ap_state_t *st, int p, int32_t e)
{
    int32_t de = ap_sub32(e, st->e_prev);
    st->ed = ap_add32(ap_mul_shift32(st->ed, cfg->da_m[p], cfg->da_s[p]),
                      ap_mul_shift32(de, cfg->db_m[p], cfg->db_s[p]));
}

static void pid_bumpless(const ap_config_t *cfg, ap_state_t *st, int p, int32_t e)
{
    int64_t lim = ap_lshift64(FINE(st->rudder_limit), AP_ISHIFT);
    int32_t pterm = ap_mul_shift32(e, cfg->kp_m[p], cfg->kp_s[p]);
    int32_t dterm = ap_mul_shift32(st->ed, cfg->kd_m[p], cfg->kd_s[p]);
    st->integ = ap_clamp64(ap_lshift64(ap_sub32(ap_sub32(st->u, pterm), dterm), AP_ISHIFT), -lim, lim);
}

static int32_t pid_output(const ap_config_t *cfg, ap_state_t *st, int p, int32_t e, int integrate)
{
    int32_t lim = FINE(st->rudder_limit);
    int32_t pterm = ap_mul_shift32(e, cfg->kp_m[p], cfg->kp_s[p]);
    int32_t dterm = ap_mul_shift32(st->ed, cfg->kd_m[p], cfg->kd_s[p]);
    int32_t u;
    if (integrate != 0) {
        int32_t esum = ap_add32(e, st->e_prev);
        int s = (int)cfg->ki_s[p] - AP_ISHIFT;
        int64_t inc;
        int32_t pre;
        if (s >= 0) {
            inc = ap_mul_shift64(esum, cfg->ki_m[p], s);
        } else {
            inc = ap_lshift64((int64_t)esum * cfg->ki_m[p], -s);
        }
        pre = ap_add32(add32_64(pterm, ap_rshift_round(st->integ, AP_ISHIFT)), dterm);
        if (!((pre >= lim && inc > 0) || (pre <= -lim && inc < 0))) {
            int64_t ilim = ap_lshift64(lim, AP_ISHIFT);
            st->integ = ap_clamp64(ap_add64(st->integ, inc), -ilim, ilim);
        }
    }
    u = ap_add32(add32_64(pterm, ap_rshift_round(st->integ, AP_ISHIFT)), dterm);
    st->u = ap_clamp32(u, -lim, lim);
    st->e_prev = e;
    return u;
}

/* ---- firmware/core/planned.py: the planned law ---------------------------------------------------- */

/* A relative change: added to the angle still to turn, in its own direction (|rem| <= REM_MAX). */
static void planned_change_heading(ap_state_t *st, int32_t arg)
{
    int32_t rem = st->rem;
    int32_t hi = (int32_t)ap_asr64((int64_t)AP_REM_MAX - rem, AP_FINE_SHIFT);
    int32_t lo = -(int32_t)ap_asr64((int64_t)AP_REM_MAX + rem, AP_FINE_SHIFT);
    int32_t a = ap_clamp32(arg, lo, hi);
    int32_t h;
    st->rem = ap_add32(rem, FINE(a)); /* |a| < HEADING_HALF */
    h = st->hts + a;
    if (h >= AP_HEADING_FULL) {
        h = h - AP_HEADING_FULL;
    }
    if (h < 0) {
        h = h + AP_HEADING_FULL;
    }
    st->hts = (uint16_t)h;
}

/* An absolute heading: the short way from the reference; exactly 180 deg turns to starboard. */
static void planned_set_heading(ap_state_t *st, int32_t hts)
{
    st->hts = (uint16_t)hts;
    st->rem = diff_fine(FINE(hts), st->pr);
}

/* The weather helm in the earth frame (planned.helm_at, helm_add, helm_seed): wn cos + we sin. */
/* a (|a| <= the integrator's limit < 2^42) times c (|c| <= 2^14), >> HELM_Q rounded half up: the
 * product and the sums below never reach int64's range, so plain arithmetic gives fixed.mul_shift64's
 * result (saturating there) without its overflow checks. */
AP_SIZE_NOINLINE static int64_t helm_mul(int64_t a, int32_t c)
{
    return ap_asr64(a * c + (INT64_C(1) << (AP_HELM_Q - 1)), AP_HELM_Q);
}

static int64_t planned_helm_at(const ap_state_t *st, int32_t c, int32_t s)
{
    return helm_mul(st->wn, c) + helm_mul(st->we, s);
}

static void planned_helm_add(ap_state_t *st, int32_t c, int32_t s, int64_t inc, int64_t ilim)
{
    inc = ap_clamp64(inc, -ilim, ilim);
    st->wn = ap_clamp64(st->wn + helm_mul(inc, c), -ilim, ilim);
    st->we = ap_clamp64(st->we + helm_mul(inc, s), -ilim, ilim);
}

static void planned_helm_seed(ap_state_t *st)
{
    int32_t ph = heading_phase(st->heading);
    st->wn = helm_mul(st->integ, sin_q14((ph + 16384) & 65535));
    st->we = helm_mul(st->integ, sin_q14(ph));
}

/* An absolute heading reached turning the named way (port = 0: starboard, 1: port), the long way if need be. */
static void planned_set_heading_dir(ap_state_t *st, int32_t hts, int port)
{
    int32_t d;
    st->hts = (uint16_t)hts;
    d = diff_fine(FINE(hts), st->pr);
    if (port == 0 && d < 0) {
        d = d + AP_FULL_FINE;
    }
    if (port != 0 && d > 0) {
        d = d - AP_FULL_FINE;
    }
    st->rem = d; /* |d| < FULL_FINE = REM_MAX */
}

/* The preset rate of the planned turn (Q(RQ) fine per tick): the preset rate of turn, or U / R. */
static int32_t planned_turn_rate(const ap_state_t *st)
{
    if (st->mode == AP_MODE_NAV && st->ntr != 0) { /* NAV turns: on the radius, on its arc once built up */
        return st->ntr == 1 && st->nrt != 0 ? st->nrt : ap_mul_shift32(st->stw, st->rad_k, AP_RAD_SHIFT);
    }
    if (st->turn_mode == AP_TURN_RADIUS) {
        return ap_mul_shift32(st->stw, st->rad_k, AP_RAD_SHIFT);
    }
    return ap_lshift32(st->rot_step, AP_RQ);
}

static void planned_engage(const ap_config_t *cfg, ap_state_t *st)
{
    st->pr = FINE(st->heading);
    st->rr = 0;
    st->rem = 0;
    st->fb = 0;
    st->rd = 0;
    st->hr = 0;
    st->wdb = cfg->swh; /* automatic weather: the calm law first (hold-off) */
    st->sr = 0;
    st->sr2 = 0;
    st->se = 0;
    st->fb2 = 0;
    st->fb3 = 0;
    st->qr1 = 0;
    st->qr2 = 0;
    st->qu1 = st->u;
    st->qu2 = st->u;
    st->vf = (int32_t)st->stw << AP_VF_Q;
    st->vf2 = st->vf;
    planned_helm_seed(st);
}

static void planned_heading_rate(ap_state_t *st, int32_t moved_fine, int fresh)
{
    if (fresh != 0) {
        st->hr = ap_add32(st->hr, (int32_t)ap_rshift_round(ap_sub32(ap_lshift32(moved_fine, AP_RQ), st->hr), 3));
    }
}

static int32_t planned_measured_rate(const ap_config_t *cfg, const ap_state_t *st)
{
    if (st->rot_age <= cfg->heading_timeout) {
        return ap_mul_shift32(st->rot, cfg->rq_m, cfg->rq_s);
    }
    return st->hr;
}

/* The speed through water low-passed over tau_v for the reference's limits; with the log lost it follows
 * the last value (planned.speed_filter). */
static void planned_speed_filter(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t u = (int32_t)st->stw << AP_VF_Q;
    if (st->stw_age > cfg->stw_timeout) {
        st->vf = u;
        st->vf2 = u;
    } else {
        st->vf = ap_add32(st->vf, ap_mul_shift32(ap_sub32(u, st->vf), cfg->vf_m, cfg->vf_s));
        st->vf2 = ap_add32(st->vf2, ap_mul_shift32(ap_sub32(st->vf, st->vf2), cfg->vf_m, cfg->vf_s));
    }
}

/* Where the filtered speed lies between the working points: lo << 16 | w (w Q12); the reference's limits
 * are interpolated there (planned.speed_segment). */
static int32_t planned_segment_at(const ap_config_t *cfg, const ap_state_t *st, int32_t vf)
{
    int32_t n = cfg->n_points;
    int32_t u, lo, k, w;
    if (st->stw_age > cfg->stw_timeout || n < 2) {
        return (int32_t)st->point << 16;
    }
    u = vf >> AP_VF_Q; /* vf >= 0 */
    if (u < cfg->us[0]) {
        return 0;
    }
    lo = 0;
    k = 0;
    while (k < AP_MAX_POINTS && lo < n - 2 && u >= cfg->us[lo + 1]) {
        lo = lo + 1;
        k = k + 1;
    }
    if (u >= cfg->us[lo + 1]) {
        return (lo + 1) << 16;
    }
    w = ap_clamp32(ap_mul_shift32(vf - ((int32_t)cfg->us[lo] << AP_VF_Q), cfg->ui_m[lo], cfg->ui_s[lo] + AP_VF_Q), 0,
                   1 << AP_SPEED_W_SHIFT);
    return (lo << 16) | w;
}

static int32_t planned_speed_segment(const ap_config_t *cfg, const ap_state_t *st)
{
    return planned_segment_at(cfg, st, st->vf);
}

/* x times the per-point coefficient m/2^s interpolated at the speed segment seg (planned.at_speed). */
static int32_t planned_at_speed(int32_t x, const int32_t *m, const uint8_t *s, int32_t seg)
{
    int lo = (int)(seg >> 16);
    int32_t w = seg & 0xFFFF;
    int32_t y = ap_mul_shift32(x, m[lo], s[lo]);
    if (w == 0) {
        return y;
    }
    return ap_add32(y, ap_mul_shift32(ap_sub32(ap_mul_shift32(x, m[lo + 1], s[lo + 1]), y), w, AP_SPEED_W_SHIFT));
}

/* The acceleration the brake is planned with: a_max at the speed the ship will have when it has braked,
 * extrapolated from the speed's trend vf2 - vf while the speed falls; computed only when the brake may bind
 * (planned._brake_accel). */
static int32_t planned_brake_accel(const ap_config_t *cfg, const ap_state_t *st, int32_t amax, int32_t d,
                                   int32_t rmax)
{
    int32_t t = ap_sub32(ap_sub32(st->vf2, st->vf), AP_TREND_DB);
    int32_t lo, tb, ub, ab;
    if (t <= 0) {
        return amax;
    }
    lo = ap_clamp32(ap_mul_shift32(st->rudder_limit, cfg->am_m[0], cfg->am_s[0]), 1, amax);
    if (ap_lshift64((int64_t)d * lo, AP_RQ + 1) >= (int64_t)rmax * rmax) {
        return amax; /* cruising at r_max whatever the brake's acceleration */
    }
    t = ap_clamp32(t, 0, AP_TREND_MAX);
    tb = ap_clamp32(ap_abs32(st->rr) / amax, 0, AP_BRAKE_TICKS_MAX); /* amax >= 1; both >= 0: truncates */
    ub = ap_sub32(ap_sub32(st->vf, t), ap_mul_shift32(t * tb, cfg->vf_m, cfg->vf_s)); /* t tb <= 2^30 */
    if (ub < 0) {
        ub = 0;
    }
    ab = planned_at_speed(st->rudder_limit, cfg->am_m, cfg->am_s, planned_segment_at(cfg, st, ub));
    return ap_clamp32(ab, lo, amax);
}

/* One step of the reference model; returns its acceleration (Q(RQ) fine per tick^2). */
static int32_t planned_reference(const ap_config_t *cfg, ap_state_t *st, int32_t seg, int hold, int32_t rm)
{
    int32_t lim = st->rudder_limit;
    int32_t rmax = planned_at_speed(lim, cfg->rm_m, cfg->rm_s, seg);
    int32_t rs = planned_turn_rate(st);
    int32_t amax, rem, d, v, rr, dv, nr, stepf, gap;
    int cruise = 1;
    int64_t x;
    if (rs < rmax) {
        rmax = rs;
    }
    if (rmax < 1) {
        rmax = 1;
    }
    amax = planned_at_speed(lim, cfg->am_m, cfg->am_s, seg);
    if (amax > cfg->ac[st->point]) {
        amax = cfg->ac[st->point]; /* the gear reaches the braking rudder in time (design accel_cap) */
    }
    if (amax < 1) {
        amax = 1;
    }
    rem = st->rem;
    d = ap_abs32(rem);
    v = rmax;
    x = 0;
    if (d != 0) { /* holding a course (rem = 0) brakes to rest whatever the acceleration */
        x = ap_lshift64((int64_t)d * planned_brake_accel(cfg, st, amax, d, rmax), AP_RQ + 1); /* d, a < 2^31: fits */
    }
    if (x < (int64_t)rmax * rmax) {
        v = (int32_t)ap_isqrt64(x); /* below rmax */
        cruise = 0;
    }
    if (rem < 0) {
        v = -v; /* 0 <= v <= rmax */
    }
    if (hold != 0 && ((rem > 0 && rm < v) || (rem < 0 && rm > v))) {
        v = rm; /* the reference waits for the ship */
        cruise = 0;
    }
    rr = st->rr;
    gap = ap_sub32(v, rr);
    dv = (int32_t)ap_asr64((int64_t)gap + (1 << (AP_CRUISE_SHIFT - 1)), AP_CRUISE_SHIFT); /* rshift_round, inline */
    if (cruise != 0 && ap_abs32(dv) <= amax && ((v > 0 && rr > 0) || (v < 0 && rr < 0))) {
        /* cruising near r_max: close the gap smoothly (the last few units at once) */
        if (dv == 0) {
            dv = gap;
        }
    } else {
        dv = ap_clamp32(gap, -amax, amax);
    }
    if (hold != 0 && ((dv > 0 && rr >= 0) || (dv < 0 && rr <= 0))) {
        dv = 0;
    }
    nr = ap_add32(rr, dv);
    stepf = (int32_t)ap_rshift_round(nr, AP_RQ);
    if ((rem > 0 && stepf >= rem) || (rem < 0 && stepf <= rem) || (rem == 0 && ap_abs32(nr) <= amax)) {
        st->pr = norm_fine(st->pr + rem); /* arrived; |rem| <= REM_MAX = one turn */
        st->rem = 0;
        nr = 0;
    } else {
        st->pr = norm_fine(st->pr + stepf); /* |stepf| < 2^24 */
        st->rem = ap_sub32(rem, stepf);
    }
    st->rr = nr;
    return ap_sub32(nr, rr);
}

static int32_t planned_deadband(const ap_config_t *cfg, int32_t e)
{
    int32_t w = cfg->weather;
    int32_t db;
    if (w == 0 || w >= AP_WEATHER_AUTO) {
        return e; /* automatic: the sea law instead of a deadband (planned_sea_weight) */
    }
    db = FINE(w * AP_WEATHER_STEP);
    return ap_sub32(e, ap_clamp32(e, -db, db));
}

/* Automatic weather: the sea weight 0 (the calm law) .. 256 (the sea law) from the yaw activity. */
static int32_t planned_sea_weight(const ap_config_t *cfg, ap_state_t *st, int32_t rm, int turning_ref, int32_t e)
{
    int32_t w, k;
    st->sr = ap_add32(st->sr, ap_mul_shift32(ap_sub32(ap_sub32(st->rr, rm), st->sr), cfg->sf_m, cfg->sf_s));
    st->sr2 = ap_add32(st->sr2, ap_mul_shift32(ap_sub32(st->sr, st->sr2), cfg->sw_m, cfg->sw_s));
    if (turning_ref == 0) {
        if (st->mode == AP_MODE_TURN || (st->mode == AP_MODE_NAV && st->ntr == AP_NTR_TURN)) {
            /* the turn has just ended: the calm law brings it home (the sea law held off again) */
            st->wdb = cfg->swh;
        }
        st->wdb = ap_add32(st->wdb, (int32_t)ap_rshift_round(ap_sub32(ap_abs32(ap_sub32(st->sr, st->sr2)), st->wdb),
                                                             AP_WDB_SHIFT));
    }
    st->se = ap_add32(st->se, ap_mul_shift32(ap_sub32(e, st->se), cfg->sw_m, cfg->sw_s));
    w = ap_clamp32(ap_mul_shift32(ap_sub32(st->wdb, cfg->sa0), cfg->sag_m, cfg->sag_s), 0, 256);
    k = ap_clamp32(ap_mul_shift32(ap_sub32(cfg->se2, ap_abs32(st->se)), cfg->seg_m, cfg->seg_s), 0, 256);
    return (int32_t)ap_rshift_round((int64_t)w * k, 8); /* w, k <= 256 */
}

/* The helm observer (fine rudder): u - (T dr/dt + r)/K through two first-order filters of tau_q. */
static int32_t planned_helm(const ap_config_t *cfg, ap_state_t *st, int p, int32_t rm)
{
    int32_t a_m = cfg->qf_m;
    int a_s = cfg->qf_s;
    int32_t r;
    st->qr1 = ap_add32(st->qr1, ap_mul_shift32(ap_sub32(rm, st->qr1), a_m, a_s));
    st->qr2 = ap_add32(st->qr2, ap_mul_shift32(ap_sub32(st->qr1, st->qr2), a_m, a_s));
    st->qu1 = ap_add32(st->qu1, ap_mul_shift32(ap_sub32(st->u, st->qu1), a_m, a_s));
    st->qu2 = ap_add32(st->qu2, ap_mul_shift32(ap_sub32(st->qu1, st->qu2), a_m, a_s));
    r = ap_add32(st->qr2, ap_mul_shift32(ap_sub32(st->qr1, st->qr2), cfg->qt_m[p], cfg->qt_s[p]));
    return ap_sub32(st->qu2, ap_mul_shift32(r, cfg->fr_m[p], cfg->fr_s[p]));
}

/* One tick of the planned law in AUTO/TURN; sets st->u and st->order. Returns 1 when clamped. */
/* the sea law's wave filter on st->fb (core change 14): a 2nd-order low-pass with a notch zero in the wave
 * band, y = LP + (w_p / w_z)^2 HP of a state variable filter (fb2 its low-pass, fb3 its band-pass) */
/* mul_shift32(a, m, AP_NOTCH_SHIFT) with the constant shift (bit for bit the same; one copy: flash) */
static int32_t NOTCH_MUL(int32_t a, int32_t m)
{
    return ap_sat32(ap_asr64((int64_t)a * m + (INT64_C(1) << (AP_NOTCH_SHIFT - 1)), AP_NOTCH_SHIFT));
}

static int32_t planned_wave_filter(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t lp = ap_add32(st->fb2, NOTCH_MUL(st->fb3, cfg->nf));
    int32_t hp = ap_sub32(ap_sub32(st->fb, lp), NOTCH_MUL(st->fb3, cfg->nq));
    st->fb3 = ap_add32(st->fb3, NOTCH_MUL(hp, cfg->nf));
    st->fb2 = lp;
    return ap_add32(lp, NOTCH_MUL(hp, cfg->ng));
}

static int planned_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok)
{
    int p = st->point;
    int32_t lim = FINE(st->rudder_limit);
    int32_t hf = FINE(st->heading);
    int32_t target = 0, rm, u, du;
    int exceeded = 0;
    if (heading_ok == 0 || st->frozen != 0) {
        st->rem = ap_clamp32(ap_add32(st->rem, diff_fine(st->pr, hf)), -AP_REM_MAX, AP_REM_MAX);
        st->pr = hf;
        st->rr = 0;
    }
    rm = planned_measured_rate(cfg, st);
    if (heading_ok == 0) {
        st->frozen = 1;
        st->fb = 0;
        st->rd = 0;
    } else {
        int hold = 0, turning_ref = 0;
        int32_t seg, acc, e, ff, raw, pre, ph, hc, hs, w, helm, fb;
        int64_t ilim;
        if (st->frozen != 0) {
            int32_t rs = planned_turn_rate(st);
            st->rr = ap_clamp32(rm, -rs, rs);
            st->frozen = 0;
        }
        if ((st->u >= lim && st->rr > 0) || (st->u <= -lim && st->rr < 0)) {
            hold = 1;
        }
        planned_speed_filter(cfg, st);
        seg = planned_speed_segment(cfg, st);
        acc = planned_reference(cfg, st, seg, hold, rm);
        if (st->rem != 0 || st->rr != 0) {
            turning_ref = 1;
        }
        e = planned_deadband(cfg, diff_fine(st->pr, hf));
        w = 0;
        helm = 0;
        if (cfg->weather >= AP_WEATHER_AUTO) { /* the detector and the helm observer: automatic setting only */
            w = planned_sea_weight(cfg, st, rm, turning_ref, e);
            helm = planned_helm(cfg, st, p, rm);
        }
        ff = ap_add32(ap_mul_shift32(st->rr, cfg->fr_m[p], cfg->fr_s[p]),
                      ap_mul_shift32(acc, cfg->fa_m[p], cfg->fa_s[p]));
        /* the damping's rate error r_r - r low-passed over tau_d (the gyro's noise; both rates lag alike) */
        st->rd = ap_add32(st->rd, ap_mul_shift32(ap_sub32(ap_sub32(st->rr, rm), st->rd), cfg->rd_m, cfg->rd_s));
        raw = ap_add32(ap_mul_shift32(e, cfg->gp_m[p], cfg->gp_s[p]), ap_mul_shift32(st->rd, cfg->gd_m[p], cfg->gd_s[p]));
        if (w > 0) {
            /* the sea law's feedback (lower bandwidth), blended in by the sea weight */
            int32_t raws = ap_add32(ap_mul_shift32(e, cfg->sp_m[p], cfg->sp_s[p]),
                                    ap_mul_shift32(ap_sub32(st->rr, rm), cfg->sd_m[p], cfg->sd_s[p]));
            raw = ap_add32(raw, (int32_t)ap_rshift_round((int64_t)ap_sub32(raws, raw) * w, 8));
        }
        st->fb = ap_add32(st->fb, ap_mul_shift32(ap_sub32(raw, st->fb), cfg->wf_m, cfg->wf_s));
        /* the sea law's wave filter (a low-pass with a notch in the wave band), blended in by the sea weight */
        /* (run with the automatic setting only, as the detector) */
        fb = st->fb;
        if (cfg->weather >= AP_WEATHER_AUTO) {
            int32_t wfb = planned_wave_filter(cfg, st);
            fb = ap_add32(fb, (int32_t)ap_rshift_round((int64_t)ap_sub32(wfb, fb) * w, 8));
        }
        ilim = ap_lshift64(lim, AP_ISHIFT);
        /* the weather helm follows the heading: fixed in the earth frame, resolved at the heading */
        ph = heading_phase(st->heading);
        hc = sin_q14((ph + 16384) & 65535);
        hs = sin_q14(ph);
        st->integ = ap_clamp64(planned_helm_at(st, hc, hs), -ilim, ilim);
        pre = ap_add32(ap_add32(ff, fb), ap_sat32(ap_rshift_round(st->integ, AP_ISHIFT)));
        if (turning_ref == 0) {
            int s = (int)cfg->gi_s[p] - AP_ISHIFT;
            int64_t inc;
            if (s >= 0) {
                inc = ap_mul_shift64(e, cfg->gi_m[p], s);
            } else {
                inc = ap_lshift64((int64_t)e * cfg->gi_m[p], -s);
            }
            if (!((pre >= lim && inc > 0) || (pre <= -lim && inc < 0))) {
                planned_helm_add(st, hc, hs, inc, ilim);
                st->integ = ap_clamp64(planned_helm_at(st, hc, hs), -ilim, ilim);
            }
            if (w > 0) {
                /* the weather helm pulled towards the helm observer's, by the sea weight (at this heading) */
                int32_t dh = ap_sub32(helm, ap_sat32(ap_rshift_round(st->integ, AP_ISHIFT)));
                planned_helm_add(st, hc, hs, ap_lshift64((int64_t)dh * w, AP_ISHIFT - AP_PULL_SHIFT), ilim);
                st->integ = ap_clamp64(planned_helm_at(st, hc, hs), -ilim, ilim);
            }
        }
        target = ap_add32(ap_add32(ff, fb), ap_sat32(ap_rshift_round(st->integ, AP_ISHIFT)));
        if (target > lim || target < -lim) {
            exceeded = 1;
        }
        target = ap_clamp32(target, -lim, lim);
    }
    /* the order: at the gear's rate, and only for a change of at least order_db (no dither) */
    u = st->u;
    du = ap_sub32(target, u);
    if (ap_abs32(du) >= cfg->order_db || target == 0 || target == lim || target == -lim) {
        u = ap_add32(u, ap_clamp32(du, -cfg->order_rate, cfg->order_rate));
    }
    st->u = ap_clamp32(u, -lim, lim);
    st->order = (int16_t)ap_clamp32(ap_sat16(ap_rshift_round(st->u, AP_FINE_SHIFT)), -st->rudder_limit,
                                    st->rudder_limit);
    return exceeded;
}

/* ---- firmware/core/autopilot.py ------------------------------------------------------------------ */

AP_NOINLINE static int32_t rot_step(int32_t rot, uint16_t ts_ms)
{
    /* rot * ts_ms * 4 / 3125, truncated; |rot| < 2^31, ts_ms < 2^16: the product fits int64 */
    int32_t step = ap_sat32(ap_div_trunc((int64_t)rot * ts_ms * 4, 3125));
    if (step < 1) {
        return 1;
    }
    return step;
}

/* Radius turns: the reference rate per 0.01 m/s, ts_ms * 2^(19 + RAD_SHIFT) / (5 R), truncated. */
AP_NOINLINE static int32_t rad_k(int32_t radius, uint16_t ts_ms)
{
    return ap_sat32(ap_div_trunc(ap_lshift64(ts_ms, 19 + AP_RAD_SHIFT), (int64_t)5 * radius));
}

AP_NOINLINE static int32_t delay_ticks(int32_t delay_ds, uint16_t ts_ms)
{
    int32_t t = ap_sat32(ap_div_trunc((int64_t)delay_ds * 100, ts_ms));
    if (t < 1) {
        return 1;
    }
    return t;
}

/* ---- NAV mode: track control (track.py) ---- */

/* atan(2^-i), i = 0..15, fine units (track.ATAN_FINE) */
static const int32_t nav_atan_table[AP_NAV_CORDIC] = {32169909, 18991006, 10034326, 5093581,
                                                      2556674,  1279584,  639948,   319993,
                                                      159999,   80000,    40000,    20000};

/* atan(y / x), fine, for 0 < x, |y| <= NAV_XMAX: CORDIC vectoring, 16 rounds of shifts and adds */
static int32_t nav_atan2(int32_t y, int32_t x)
{
    int32_t z = 0, nx;
    int i;
    x = x * 16; /* |x|, |y| <= 2^24: the rounds stay below 2^28 * 1.65 */
    y = y * 16;
    for (i = 0; i < AP_NAV_CORDIC; i++) {
        if (y > 0) {
            nx = x + (y >> i);
            y = y - (x >> i);
            z = z + nav_atan_table[i];
        } else {
            nx = x - (y >> i);
            y = y + (x >> i);
            z = z - nav_atan_table[i];
        }
        x = nx;
    }
    return z;
}

static int32_t nav_cos_q14(int32_t a)
{
    if (a < 0) {
        a = a + AP_HEADING_FULL;
    }
    return sin_q14((heading_phase(a) + 16384) & 65535);
}

static int32_t nav_sin_q14(int32_t a)
{
    if (a < 0) {
        a = a + AP_HEADING_FULL;
    }
    return sin_q14(heading_phase(a));
}

static int32_t nav_diff_wire(int32_t a, int32_t b)
{
    int32_t d = a - b;
    if (d > AP_HEADING_HALF) {
        return d - AP_HEADING_FULL;
    }
    if (d <= -AP_HEADING_HALF) {
        return d + AP_HEADING_FULL;
    }
    return d;
}

static int32_t nav_leg_xte(const ap_state_t *st, int32_t b)
{
    return ap_mul_shift32(st->dwp, nav_sin_q14(b - (int32_t)st->bwp), 14); /* a difference within a turn */
}

static void nav_ages(const ap_inputs_t *in, ap_state_t *st)
{
    if (in->xte_fresh != 0) {
        st->xte = ap_clamp32(in->xte, -AP_NAV_XMAX, AP_NAV_XMAX);
        st->xte_age = 0;
    } else if (st->xte_age < AP_AGE_MAX) {
        st->xte_age = (uint16_t)(st->xte_age + 1);
    }
    if (in->nav_fresh != 0) {
        st->btk = (uint16_t)ap_clamp32(in->btk, 0, AP_HEADING_FULL - 1);
        st->bwp = (uint16_t)ap_clamp32(in->bwp, 0, AP_HEADING_FULL - 1);
        st->dwp = ap_clamp32(in->dwp, 0, AP_NAV_XMAX);
        st->bnx = (uint16_t)ap_clamp32(in->bnx, 0, AP_HEADING_FULL - 1);
        st->nxv = in->bnx_ok != 0 ? 1 : 0;
        st->narr = (uint8_t)(in->arrival & (AP_NAV_ARRIVAL | AP_NAV_PERPENDICULAR));
        st->nav_age = 0;
    } else if (st->nav_age < AP_AGE_MAX) {
        st->nav_age = (uint16_t)(st->nav_age + 1);
    }
}

static int nav_position_ok(const ap_config_t *cfg, const ap_state_t *st)
{
    return st->xte_age <= cfg->nav_timeout && st->nav_age <= cfg->nav_timeout;
}

static void nav_set_xte_limit(ap_state_t *st, int32_t arg)
{
    st->xte_limit = (uint16_t)ap_clamp32(ap_abs32(arg), AP_XTE_LIMIT_MIN, AP_XTE_LIMIT_MAX);
}

static void nav_set_lookahead(ap_state_t *st, int32_t arg)
{
    int32_t a = ap_abs32(arg);
    if (a != 0) {
        a = ap_clamp32(a, AP_NAV_LA_MIN, AP_LOOKAHEAD_MAX);
    }
    st->nla = (uint16_t)a;
}

static void nav_leave(ap_state_t *st)
{
    st->mode = AP_MODE_AUTO;
    st->ntr = AP_NTR_TRACK;
}

static int32_t nav_lookahead(const ap_config_t *cfg, const ap_state_t *st)
{
    int p = st->point;
    if (st->nla != 0) {
        return (int32_t)st->nla * 100;
    }
    return ap_clamp32((int32_t)cfg->nl0[p] * 100 + (int32_t)st->stw * cfg->nlt[p], AP_NAV_DMIN, AP_NAV_XMAX);
}

/* the reference's a_max at the active working point (track.amax_nav) */
static int32_t nav_amax(const ap_config_t *cfg, const ap_state_t *st)
{
    return ap_mul_shift32(st->rudder_limit, cfg->am_m[st->point], cfg->am_s[st->point]);
}

/* half the time the reference builds the rate r up at amax, ticks (track.ramp_ticks) */
static int32_t nav_ramp_ticks(int32_t r, int32_t amax)
{
    return ap_clamp32(ap_abs32(r) / (ap_lshift32(amax, 1) | 1), 0, AP_NAV_RAMP_MAX); /* > 0: truncation */
}

/* 2 at the wheel-over point of the turn onto the next leg, 1 within NAV_WARN_S of it, else 0
   (track.wheel_over: eps = y - R (1 - cos a) against lead sin a, on the arc tangent to both legs) */
static int nav_wheel_over(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t d = nav_diff_wire(st->bnx, st->btk);
    int32_t a = ap_abs32(d), s;
    int32_t y = nav_leg_xte(st, st->bnx);
    int32_t eps, ramp, lead, rs;
    if (a > AP_NAV_TURN_MAX) {
        a = AP_NAV_TURN_MAX;
    }
    s = nav_sin_q14(a);
    if (d < 0) {
        y = -y;
    }
    eps = ap_sub32(y, ap_mul_shift32((int32_t)st->radius * (16384 - nav_cos_q14(a)), 100, 14));
    rs = ap_mul_shift32(st->stw, st->rad_k, AP_RAD_SHIFT);
    ramp = nav_ramp_ticks(rs, nav_amax(cfg, st));
    /* cm: stw * nld < 2^26; (stw * ramp >> 10) * (ts * 1049 >> 10) < 2^19 * 2^10: the sum fits int32 */
    lead = (int32_t)st->stw * cfg->nld[st->point] + (((int32_t)st->stw * ramp) >> 10) * (((int32_t)cfg->ts_ms * 1049) >> 10);
    if (eps <= ap_mul_shift32(lead, s, 14)) {
        /* the turn's end aimed inside by phi lead / 2 (track.wheel_over) */
        eps = ap_mul_shift32(lead, ap_mul_shift32(rs, ramp * 537, AP_RQ + 16), 26); /* >= 0 */
        st->nbk = (uint8_t)(eps > 255 ? 255 : eps);
        return 2;
    }
    if (eps <= ap_mul_shift32(lead + (int32_t)st->stw * AP_NAV_WARN_S, s, 14)) {
        return 1;
    }
    return 0;
}

/* the cross-track error from the turn's new leg, cm (track.new_leg_xte) */
static int32_t nav_new_leg_xte(const ap_state_t *st)
{
    if (ap_abs32(nav_diff_wire(st->btk, st->ntk)) < AP_NAV_LEG_TOL) {
        return st->xte;
    }
    return nav_leg_xte(st, st->ntk);
}

/* the NAV turn's rate on the arc tangent to both legs (track.turn_step) */
static void nav_turn_step(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t rs = ap_mul_shift32(st->stw, st->rad_k, AP_RAD_SHIFT);
    int32_t y, crab, yd, eps, corr;
    if (st->nrt == 0) { /* the reference still building its rate up (at U/R) */
        if (ap_abs32(st->rr) >= rs - (rs >> 4)) {
            st->nrt = rs;
        }
        return;
    }
    y = nav_new_leg_xte(st);
    if (st->rem < 0) { /* a turn to port */
        y = -y;
    }
    crab = ap_mul_shift32(st->nbo, nav_cos_q14((int32_t)st->heading - st->nob), 10);
    yd = ap_add32(ap_mul_shift32((int32_t)st->radius * (16384 - nav_cos_q14((int32_t)st->ntk - st->heading + crab)), 100, 14),
                  st->nbk * 100);
    eps = ap_sub32(y, yd); /* |y| <= 2^24, yd < 2^23: within nav_atan2's rounds */
    corr = nav_atan2(eps, nav_lookahead(cfg, st));
    /* within U/R / 4 .. 4 U/R (the reference caps it at the rudder limit's rate) */
    st->nrt = ap_clamp32(ap_sub32(rs, ap_mul_shift32(rs, corr, AP_NAV_ARC_SHIFT)), rs >> AP_NAV_ARC_MIN_SHIFT,
                         ap_lshift32(rs, AP_NAV_ARC_MIN_SHIFT));
}

static uint16_t nav_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok)
{
    uint16_t al = 0;
    if (!nav_position_ok(cfg, st)) {
        nav_leave(st);
        st->nev = (uint8_t)(st->nev | AP_NEV_LOST);
        planned_set_heading(st, st->hts);
        return al;
    }
    if ((st->narr & (AP_NAV_ARRIVAL | AP_NAV_PERPENDICULAR)) != 0 && st->nxv == 0 && st->ntr != AP_NTR_TURN) {
        nav_leave(st);
        st->nev = (uint8_t)(st->nev | AP_NEV_END);
        planned_set_heading(st, st->btk);
        return al;
    }
    if (st->ntr == AP_NTR_TURN) {
        al = (uint16_t)(al | AP_ALARM_WHEEL_OVER);
        if (st->rem == 0 && st->rr == 0) {
            st->ntr = AP_NTR_AFTER;
        } else if (st->nav_age == 0) {
            nav_turn_step(cfg, st); /* with each fix the plotter sends */
        }
    } else if (st->ntr == AP_NTR_TRACK && st->nxv != 0 &&
               ap_abs32(nav_diff_wire(st->bnx, st->btk)) >= AP_NAV_TURN_MIN) {
        int w = nav_wheel_over(cfg, st);
        if (w == 2) {
            int32_t d = nav_diff_wire(st->bnx, st->btk);
            st->ntr = AP_NTR_TURN;
            st->ntk = st->bnx;
            /* the integral onto the new leg: the cross current seen on the old leg, projected on it */
            st->nbo = (int8_t)ap_clamp32(st->nbeta >> (AP_FINE_SHIFT + 4), -127, 127);
            st->nob = st->btk;
            st->nbeta = ap_mul_shift32(st->nbeta, nav_cos_q14(d), 14);
            planned_set_heading_dir(st, st->bnx, d < 0 ? 1 : 0);
            st->nrt = 0; /* U/R while the rate builds up */
            al = (uint16_t)(al | AP_ALARM_WHEEL_OVER);
        } else if (w == 1) {
            al = (uint16_t)(al | AP_ALARM_COURSE_CHANGE);
        }
    }
    if (st->ntr != AP_NTR_TURN) {
        int32_t bt = st->btk, e = st->xte, dl, corr, h;
        dl = nav_lookahead(cfg, st);
        if (st->ntr == AP_NTR_AFTER) { /* after the turn: the new leg (until the plotter has sequenced) */
            bt = st->ntk;
            e = nav_new_leg_xte(st);
            if (ap_abs32(nav_diff_wire(st->btk, st->ntk)) < AP_NAV_LEG_TOL) {
                st->ntr = AP_NTR_TRACK;
            }
        }
        corr = ap_clamp32(nav_atan2(e, dl), -AP_NAV_LOS_MAX, AP_NAV_LOS_MAX);
        if (heading_ok && st->ntr == AP_NTR_TRACK && ap_abs32(e) < (dl >> AP_NAV_BAND_SHIFT)) {
            int p = st->point;
            st->nbeta = ap_clamp32(ap_sub32(st->nbeta, ap_mul_shift32(e, cfg->ni_m[p], cfg->ni_s[p])), -cfg->nbmax,
                                   cfg->nbmax);
        }
        h = fine_to_wire(norm_fine(ap_add32(ap_sub32(FINE(bt), corr), st->nbeta)));
        if (ap_abs32(nav_diff_wire(h, st->hts)) >= AP_NAV_STEP) {
            planned_set_heading(st, h);
        }
        if (heading_ok && ap_abs32(diff_fine(FINE(st->heading), FINE(bt))) > FINE(cfg->ncdl)) {
            al = (uint16_t)(al | AP_ALARM_COURSE_DIFF);
        }
    }
    if (ap_abs32(st->xte) > (int32_t)st->xte_limit * 100) {
        al = (uint16_t)(al | AP_ALARM_XTE);
    }
    if (st->stw < cfg->numin) {
        al = (uint16_t)(al | AP_ALARM_LOW_SPEED);
    }
    return al;
}

static uint16_t nav_event_alarms(const ap_state_t *st)
{
    uint16_t al = 0;
    if ((st->nev & AP_NEV_END) != 0) {
        al = (uint16_t)(al | AP_ALARM_END_OF_TRACK);
    }
    if ((st->nev & AP_NEV_LOST) != 0) {
        al = (uint16_t)(al | AP_ALARM_POSITION_LOST);
    }
    return al;
}

/* Every field to its power-on value (Python: io.State.clear); ap_reset starts from it. Every field is 0
 * but the ages and the turn mode: the record is zeroed byte by byte (through a volatile pointer, so that
 * the compiler does not turn the loop into a memset call: the core calls no library), then those set. */
static void state_clear(ap_state_t *st)
{
    volatile uint8_t *b = (volatile uint8_t *)st;
    uint32_t i;
    for (i = 0; i < (uint32_t)sizeof(*st); i++) {
        b[i] = 0;
    }
    st->heading_age = AP_AGE_MAX; /* mode STANDBY and turn mode RATE are 0 (checked below) */
    st->rot_age = AP_AGE_MAX;
    st->stw_age = AP_AGE_MAX;
    st->rudder_age = AP_AGE_MAX;
    st->xte_age = AP_AGE_MAX;
    st->nav_age = AP_AGE_MAX;
}
typedef char ap_assert_clear_zero[(AP_MODE_STANDBY == 0 && AP_TURN_RATE == 0) ? 1 : -1];

void ap_reset(const ap_config_t *cfg, ap_state_t *st, uint8_t boot_alarms)
{
    state_clear(st); /* STANDBY, every input aged out, no alarm, the integrator empty */
    st->point = (uint8_t)ap_clamp32(cfg->default_point, 0, (int32_t)cfg->n_points - 1);
    st->cand = st->point;
    st->unacked = boot_alarms;
    st->rudder_limit = (int16_t)ap_clamp32(cfg->rudder_limit, AP_RUDDER_LIMIT_MIN, cfg->rudder_max);
    st->off_heading_limit = (uint16_t)ap_clamp32(cfg->off_heading_limit, AP_OFF_HEADING_MIN, AP_HEADING_HALF);
    st->off_heading_delay = (uint16_t)ap_clamp32(cfg->off_heading_delay, 0, AP_OFF_HEADING_DELAY_MAX);
    st->offh_delay_ticks = delay_ticks(st->off_heading_delay, cfg->ts_ms);
    st->rot_preset = ap_clamp32(cfg->rot_preset, AP_ROT_MIN, AP_ROT_MAX);
    st->rot_step = rot_step(st->rot_preset, cfg->ts_ms);
    st->turn_mode = (uint8_t)(cfg->turn_mode == AP_TURN_RADIUS ? AP_TURN_RADIUS : AP_TURN_RATE);
    st->radius = (uint16_t)ap_clamp32(cfg->radius, AP_RADIUS_MIN, AP_RADIUS_MAX);
    st->rad_k = rad_k(st->radius, cfg->ts_ms);
    nav_set_xte_limit(st, cfg->xte_limit);
    nav_set_lookahead(st, cfg->lookahead);
}

static void engage(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t rud, lim;
    st->mode = AP_MODE_AUTO;
    st->hts = st->heading;
    st->ramp = FINE(st->heading);
    st->pf = st->ramp;
    st->e_prev = 0;
    st->ed = 0;
    st->frozen = 0;
    rud = st->order;
    if (st->rudder_age <= cfg->rudder_timeout) {
        rud = st->rudder;
    }
    lim = st->rudder_limit;
    rud = ap_clamp32(rud, -lim, lim);
    st->u = FINE(rud);
    st->integ = ap_lshift64(st->u, AP_ISHIFT);
    st->order = (int16_t)rud; /* |rud| <= rudder_limit <= rudder_max: an int16 */
    st->offh_ticks = 0;
    st->steer_model = st->u;
    st->steer_ticks = 0;
    planned_engage(cfg, st);
}

/* ---- firmware/core/trial.py: the TRIAL mode (sea-trial rudder pattern) ----------------------------- */

static int8_t trial_lfsr(ap_state_t *st)
{
    uint8_t lf = st->tlf;
    uint8_t b = (uint8_t)(((lf >> 6) ^ (lf >> 5)) & 1u);
    st->tlf = (uint8_t)(((unsigned)lf << 1 | b) & 127u);
    return b != 0 ? 1 : -1;
}

AP_NOINLINE static void trial_start(const ap_config_t *cfg, ap_state_t *st, int32_t arg)
{
    int32_t lim = st->rudder_limit;
    int32_t amp = arg;
    if (amp == 0) {
        amp = AP_TRIAL_AMP;
    }
    amp = ap_clamp32(amp, AP_TRIAL_AMP_MIN, AP_TRIAL_AMP_MAX);
    st->mode = AP_MODE_TRIAL;
    st->tph = AP_TRIAL_PRBS;
    st->tcnt = 0;
    st->tbit = 0;
    st->tamp = (int16_t)amp;
    st->tsec = (uint16_t)ap_clamp64(ap_div_trunc(1000, cfg->ts_ms), 1, 1000);
    st->tbias = (int16_t)ap_clamp32(ap_sat16(ap_rshift_round(st->integ, AP_ISHIFT + AP_FINE_SHIFT)), -lim, lim);
    st->thdg = st->heading;
    st->tlf = AP_TRIAL_SEED;
    st->tsg = trial_lfsr(st);
}

static void trial_abort(ap_state_t *st)
{
    if (st->tph != AP_TRIAL_END) {
        st->tph = AP_TRIAL_END;
        st->tcnt = 0;
    }
}

/* held heading - heading (fine) for the outputs; the pattern's order in st->order and st->u */
AP_SIZE_NOINLINE static int32_t trial_step(ap_state_t *st, int heading_ok)
{
    int32_t e = 0, lim = st->rudder_limit, amp = 0, bound;
    int32_t tsec = st->tsec;
    if (heading_ok == 0) {
        trial_abort(st);
    }
    st->tcnt = st->tcnt < 0 ? 0 : (st->tcnt < AP_COUNT_MAX ? st->tcnt + 1 : AP_COUNT_MAX);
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
        /* |tbias| <= lim, |amp| <= 1745: the sum fits int32 */
        st->order = (int16_t)ap_clamp32(st->tbias + st->tsg * amp, -lim, lim);
    }
    st->u = FINE(st->order);
    return -e;
}

static void command(const ap_config_t *cfg, ap_state_t *st, uint8_t cmd, int32_t arg, ap_outputs_t *out,
                    int heading_ok)
{
    int autom = st->mode == AP_MODE_AUTO || st->mode == AP_MODE_TURN || st->mode == AP_MODE_NAV;
    if (st->mode == AP_MODE_NAV && (cmd == AP_CMD_ENGAGE || cmd == AP_CMD_SET_HEADING ||
                                    cmd == AP_CMD_CHANGE_HEADING || cmd == AP_CMD_SET_HEADING_STBD ||
                                    cmd == AP_CMD_SET_HEADING_PORT)) {
        nav_leave(st); /* a heading order (or ENGAGE) in NAV: heading mode, the order applies below */
        if (cmd == AP_CMD_ENGAGE) {
            return;
        }
    }
    if (st->mode == AP_MODE_TRIAL && (cmd == AP_CMD_STANDBY || cmd == AP_CMD_SET_HEADING ||
                                      cmd == AP_CMD_CHANGE_HEADING || cmd == AP_CMD_TRIAL ||
                                      cmd == AP_CMD_SET_HEADING_STBD || cmd == AP_CMD_SET_HEADING_PORT)) {
        trial_abort(st); /* a steering command ends the trial: midships, then STANDBY */
        return;
    }
    switch (cmd) {
    case AP_CMD_ENGAGE:
        if (st->mode != AP_MODE_AUTO && st->mode != AP_MODE_TURN) {
            if (heading_ok) {
                engage(cfg, st);
            } else {
                out->status = (uint8_t)(out->status | AP_STATUS_ENGAGE_REFUSED);
            }
        }
        break;
    case AP_CMD_STANDBY:
        st->mode = AP_MODE_STANDBY;
        break;
    case AP_CMD_SET_HEADING:
        if (autom) {
            if (cfg->law == AP_LAW_PLANNED) {
                planned_set_heading(st, ap_clamp32(arg, 0, AP_HEADING_FULL - 1));
            } else {
                st->hts = (uint16_t)norm_wire(ap_clamp32(arg, 0, AP_HEADING_FULL - 1));
            }
        }
        break;
    case AP_CMD_CHANGE_HEADING:
        if (autom) {
            if (cfg->law == AP_LAW_PLANNED) {
                planned_change_heading(st, ap_clamp32(arg, 1 - AP_HEADING_HALF, AP_HEADING_HALF - 1));
            } else {
                st->hts =
                    (uint16_t)norm_wire(st->hts + ap_clamp32(arg, 1 - AP_HEADING_HALF, AP_HEADING_HALF - 1));
            }
        }
        break;
    case AP_CMD_SET_RUDDER_LIMIT:
        st->rudder_limit = (int16_t)ap_clamp32(arg, AP_RUDDER_LIMIT_MIN, cfg->rudder_max);
        out->settings_dirty = 1;
        break;
    case AP_CMD_SET_OFF_HEADING_LIMIT:
        st->off_heading_limit = (uint16_t)ap_clamp32(arg, AP_OFF_HEADING_MIN, AP_HEADING_HALF);
        out->settings_dirty = 1;
        break;
    case AP_CMD_OVERRIDE_RUDDER:
        st->mode = AP_MODE_OVERRIDE;
        st->order = (int16_t)ap_clamp32(arg, -cfg->rudder_max, cfg->rudder_max);
        st->u = FINE(st->order);
        break;
    case AP_CMD_ACK:
        st->unacked = 0;
        st->nev = 0;
        break;
    case AP_CMD_SET_ROT:
        st->rot_preset = ap_clamp32(ap_abs32(arg), AP_ROT_MIN, AP_ROT_MAX);
        st->rot_step = rot_step(st->rot_preset, cfg->ts_ms);
        out->settings_dirty = 1;
        break;
    case AP_CMD_SET_OFF_HEADING_DELAY:
        st->off_heading_delay = (uint16_t)ap_clamp32(arg, 0, AP_OFF_HEADING_DELAY_MAX);
        st->offh_delay_ticks = delay_ticks(st->off_heading_delay, cfg->ts_ms);
        out->settings_dirty = 1;
        break;
    case AP_CMD_TRIAL:
        if (st->mode == AP_MODE_AUTO && heading_ok) {
            trial_start(cfg, st, arg);
        }
        break;
    case AP_CMD_SET_HEADING_STBD:
    case AP_CMD_SET_HEADING_PORT:
        if (autom) {
            if (cfg->law == AP_LAW_PLANNED) {
                planned_set_heading_dir(st, ap_clamp32(arg, 0, AP_HEADING_FULL - 1),
                                        cmd == AP_CMD_SET_HEADING_PORT ? 1 : 0);
            } else {
                st->hts = (uint16_t)norm_wire(ap_clamp32(arg, 0, AP_HEADING_FULL - 1));
            }
        }
        break;
    case AP_CMD_SET_RADIUS:
        st->radius = (uint16_t)ap_clamp32(ap_abs32(arg), AP_RADIUS_MIN, AP_RADIUS_MAX);
        st->rad_k = rad_k(st->radius, cfg->ts_ms);
        out->settings_dirty = 1;
        break;
    case AP_CMD_SET_TURN_MODE:
        if (arg == AP_TURN_RATE || arg == AP_TURN_RADIUS) {
            st->turn_mode = (uint8_t)arg;
            out->settings_dirty = 1;
        }
        break;
    case AP_CMD_NAV:
        if (st->mode != AP_MODE_NAV) {
            int ok = heading_ok && nav_position_ok(cfg, st) && cfg->law == AP_LAW_PLANNED;
            if (ok && st->mode != AP_MODE_AUTO && st->mode != AP_MODE_TURN) {
                engage(cfg, st); /* from STANDBY / OVERRIDE / TRIAL: engage, then NAV */
            }
            if (ok) {
                st->mode = AP_MODE_NAV;
                st->ntr = AP_NTR_TRACK;
                st->nbeta = 0;
                st->nev = 0;
            } else {
                out->status = (uint8_t)(out->status | AP_STATUS_ENGAGE_REFUSED);
            }
        }
        break;
    case AP_CMD_SET_XTE_LIMIT:
        nav_set_xte_limit(st, arg);
        out->settings_dirty = 1;
        break;
    case AP_CMD_SET_LOOKAHEAD:
        nav_set_lookahead(st, arg);
        out->settings_dirty = 1;
        break;
    default:
        break;
    }
}

/* clamp(n + 1, 0, COUNT_MAX): the saturating tick counters (n + 1 <= 0 exactly when n < 0) */
static int32_t count_up(int32_t n) { return n < 0 ? 0 : (n < AP_COUNT_MAX ? n + 1 : AP_COUNT_MAX); }

AP_SIZE_NOINLINE static int schedule(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t c, hyst;
    if (st->stw_age > cfg->stw_timeout) {
        st->cand = st->point;
        st->cand_ticks = 0;
        return 0;
    }
    hyst = cfg->hyst;
    if (st->mode == AP_MODE_STANDBY) {
        hyst = 0;
    }
    c = indicated_point(cfg, st->point, st->stw, hyst);
    if (c == st->point) {
        st->cand = (uint8_t)c;
        st->cand_ticks = 0;
        return 0;
    }
    if (c == st->cand) {
        st->cand_ticks = count_up(st->cand_ticks);
    } else {
        st->cand = (uint8_t)c;
        st->cand_ticks = 1;
    }
    if (st->cand_ticks >= cfg->dwell_ticks || st->mode == AP_MODE_STANDBY) {
        st->point = (uint8_t)c;
        st->cand_ticks = 0;
        st->switches = count_up(st->switches);
        return 1;
    }
    return 0;
}

static void setpoint_path(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t target = FINE(st->hts);
    int p = st->point;
    int32_t step, cap, d;
    if (cfg->two_dof == 0) {
        st->ramp = target;
        st->pf = target;
        return;
    }
    step = st->rot_step;
    cap = ap_mul_shift32(st->rudder_limit, cfg->cap_m[p], cfg->cap_s[p]);
    if (cap > 0 && cap < step) {
        step = cap;
    }
    d = diff_fine(target, st->ramp);
    if (d > step) {
        st->ramp = norm_fine(st->ramp + step); /* 0 < step < d <= HALF_FINE */
    } else if (d < -step) {                    /* step >= 1: -step cannot overflow */
        st->ramp = norm_fine(st->ramp - step);
    } else {
        st->ramp = target;
    }
    /* a prefilter gain in [0, 1): the correction is below half a turn */
    st->pf = norm_fine(st->pf + ap_mul_shift32(diff_fine(st->ramp, st->pf), cfg->pf_m[p], cfg->pf_s[p]));
}

/* The setpoint the loop follows: the prefilter's zero, sp = pf + c (ramp - pf), c in [0, 1). */
static int32_t shaped_setpoint(const ap_config_t *cfg, const ap_state_t *st)
{
    int p = st->point;
    return norm_fine(st->pf + ap_mul_shift32(diff_fine(st->ramp, st->pf), cfg->pz_m[p], cfg->pz_s[p]));
}

/* 1 when the ship must be turning: a valid |rate of turn| or |rudder feedback| above its threshold */
static int turning(const ap_config_t *cfg, const ap_state_t *st)
{
    if (st->rot_age <= cfg->heading_timeout && ap_abs32(st->rot) > AP_FREEZE_ROT) {
        return 1;
    }
    if (st->rudder_age <= cfg->rudder_timeout && ap_abs32(st->rudder) > AP_FREEZE_RUDDER) {
        return 1;
    }
    return 0;
}

static int steering_check(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t order, fb, m, d, lag_fb, lag_m;
    if (st->rudder_age > cfg->rudder_timeout) {
        return 1;
    }
    order = FINE(st->order);
    fb = FINE(st->rudder);
    m = st->steer_model;
    d = ap_sub32(order, m);
    if (d > cfg->steer_rate) {
        m = ap_add32(m, cfg->steer_rate);
    } else if (d < -cfg->steer_rate) { /* trusted configuration: steer_rate >= 0, -steer_rate fits */
        m = ap_sub32(m, cfg->steer_rate);
    } else {
        m = order;
    }
    lag_fb = ap_abs32(ap_sub32(order, fb));
    lag_m = ap_abs32(ap_sub32(order, m));
    if (lag_fb < lag_m) {
        m = fb;
        lag_m = lag_fb;
    }
    st->steer_model = m;
    if (lag_fb > ap_add32(lag_m, FINE(cfg->steer_tol))) {
        st->steer_ticks = count_up(st->steer_ticks);
    } else {
        st->steer_ticks = 0;
    }
    if (st->steer_ticks > cfg->steer_delay) {
        return 1;
    }
    return 0;
}

void ap_step(const ap_config_t *cfg, ap_state_t *st, const ap_inputs_t *in, ap_outputs_t *out)
{
    int heading_ok, switched, moved = 0, frozen_hdg;
    uint8_t mode, exceeded = 0, offh = 0, status;
    uint16_t active = 0;
    int32_t e = 0, err_wire, sp;

    out->status = 0;
    out->settings_dirty = 0;
    st->ticks = count_up(st->ticks);

    /* 1. input ages (the core's own clock is the tick count) */
    if (in->heading_fresh != 0) {
        uint16_t h = (uint16_t)norm_wire(in->heading);
        if (h != st->heading) {
            moved = 1;
        }
        /* the rate of turn from the heading (planned law's fallback), from consecutive fresh samples */
        planned_heading_rate(st, diff_fine(FINE(h), FINE(st->heading)), st->heading_age <= 1 ? 1 : 0);
        st->heading = h;
        st->heading_age = 0;
    } else if (st->heading_age < AP_AGE_MAX) {
        st->heading_age = (uint16_t)(st->heading_age + 1);
    }
    if (in->rot_fresh != 0) {
        st->rot = in->rot;
        st->rot_age = 0;
    } else if (st->rot_age < AP_AGE_MAX) {
        st->rot_age = (uint16_t)(st->rot_age + 1);
    }
    if (in->stw_fresh != 0) {
        st->stw = in->stw;
        st->stw_age = 0;
    } else if (st->stw_age < AP_AGE_MAX) {
        st->stw_age = (uint16_t)(st->stw_age + 1);
    }
    if (in->rudder_fresh != 0) {
        st->rudder = in->rudder;
        st->rudder_age = 0;
    } else if (st->rudder_age < AP_AGE_MAX) {
        st->rudder_age = (uint16_t)(st->rudder_age + 1);
    }
    nav_ages(in, st);
    /* frozen heading: no fresh sample moved for freeze_window ticks of a valid heading while the ship must
     * be turning; held until a fresh sample differs from the last one (freeze_ticks <= freeze_window) */
    if (moved != 0) {
        st->freeze_ticks = 0;
    } else if (st->freeze_ticks < cfg->freeze_window) {
        if (st->heading_age <= cfg->heading_timeout && turning(cfg, st) != 0) {
            st->freeze_ticks = (uint16_t)(st->freeze_ticks + 1);
        } else {
            st->freeze_ticks = 0;
        }
    }
    frozen_hdg = st->freeze_ticks >= cfg->freeze_window;
    heading_ok = st->heading_age <= cfg->heading_timeout && st->freeze_ticks < cfg->freeze_window;

    /* 2. operator command */
    if (in->cmd != 0) {
        command(cfg, st, in->cmd, in->cmd_arg, out, heading_ok);
    }

    /* 3. speed scheduling */
    switched = schedule(cfg, st);

    /* 4-5. setpoint path and control law */
    mode = st->mode;
    sp = st->pf;
    if (mode == AP_MODE_STANDBY) {
        if (heading_ok) {
            st->hts = st->heading;
            st->ramp = FINE(st->heading);
            st->pf = st->ramp;
            st->pr = st->ramp;
        }
        st->integ = 0;
        st->ed = 0;
        st->e_prev = 0;
        st->u = 0;
        st->frozen = 0;
        st->offh_ticks = 0;
        st->steer_ticks = 0;
        st->steer_model = FINE(st->rudder);
        st->order = 0;
    } else if (mode == AP_MODE_OVERRIDE) {
        st->integ = 0;
        st->ed = 0;
        st->offh_ticks = 0;
    } else if (mode == AP_MODE_TRIAL) {
        e = trial_step(st, heading_ok);
        sp = FINE(st->thdg);
        st->offh_ticks = 0;
        if (!heading_ok) {
            active = (uint16_t)(active | AP_ALARM_HEADING_LOST);
            if (frozen_hdg) {
                active = (uint16_t)(active | AP_ALARM_HEADING_FROZEN);
            }
        }
    } else if (cfg->law == AP_LAW_PLANNED) {
        if (mode == AP_MODE_NAV) {
            active = (uint16_t)(active | nav_step(cfg, st, heading_ok));
        }
        exceeded = (uint8_t)planned_step(cfg, st, heading_ok);
        sp = st->pr;
        if (heading_ok) {
            e = diff_fine(sp, FINE(st->heading));
        } else {
            active = (uint16_t)(active | AP_ALARM_HEADING_LOST);
            if (frozen_hdg) {
                active = (uint16_t)(active | AP_ALARM_HEADING_FROZEN);
            }
        }
        if (st->mode != AP_MODE_NAV) {
            if (st->rem != 0 || st->rr != 0) {
                st->mode = AP_MODE_TURN;
            } else {
                st->mode = AP_MODE_AUTO;
            }
        }
    } else {
        setpoint_path(cfg, st);
        sp = shaped_setpoint(cfg, st);
        if (heading_ok) {
            int p;
            int32_t u, lim;
            e = diff_fine(sp, FINE(st->heading));
            if (st->frozen != 0) {
                st->e_prev = e;
                st->ed = 0;
                st->frozen = 0;
            }
            p = st->point;
            pid_derivative(cfg, st, p, e);
            if (switched != 0 && cfg->bumpless != 0) {
                pid_bumpless(cfg, st, p, e);
                u = pid_output(cfg, st, p, e, 0);
            } else {
                u = pid_output(cfg, st, p, e, 1);
            }
            lim = FINE(st->rudder_limit);
            if (u > lim || u < -lim) {
                exceeded = 1;
            }
            st->order = (int16_t)ap_clamp32(ap_sat16(ap_rshift_round(st->u, AP_FINE_SHIFT)), -st->rudder_limit,
                                            st->rudder_limit);
        } else {
            /* heading lost (or frozen): integrator frozen, rudder to midships */
            st->frozen = 1;
            st->u = 0;
            st->order = 0;
            active = (uint16_t)(active | AP_ALARM_HEADING_LOST);
            if (frozen_hdg) {
                active = (uint16_t)(active | AP_ALARM_HEADING_FROZEN);
            }
        }
        if (st->ramp != FINE(st->hts)) {
            st->mode = AP_MODE_TURN;
        } else {
            st->mode = AP_MODE_AUTO;
        }
    }

    /* 6. supervision */
    err_wire = (int32_t)ap_rshift_round(e, AP_FINE_SHIFT); /* |e| <= HALF_FINE */
    active = (uint16_t)(active | nav_event_alarms(st));
    if (st->mode == AP_MODE_AUTO || st->mode == AP_MODE_TURN || st->mode == AP_MODE_NAV) {
        if (heading_ok && ap_abs32(err_wire) > st->off_heading_limit) {
            offh = 1;
            st->offh_ticks = count_up(st->offh_ticks);
        } else {
            st->offh_ticks = 0;
        }
        if (st->offh_ticks > st->offh_delay_ticks) {
            active = (uint16_t)(active | AP_ALARM_OFF_HEADING);
        }
        if (st->stw_age > cfg->stw_timeout) {
            active = (uint16_t)(active | AP_ALARM_SPEED_LOST);
        }
    }
    if (st->mode != AP_MODE_STANDBY) {
        if (steering_check(cfg, st) != 0) {
            active = (uint16_t)(active | AP_ALARM_STEERING_FAILURE);
        }
    }
    if (in->overrun != 0) {
        active = (uint16_t)(active | AP_ALARM_TASK_OVERRUN);
    }
    st->unacked = (uint16_t)(st->unacked | ((unsigned)active & ~(unsigned)st->active));
    st->active = active;

    /* 7. outputs */
    out->rudder_order = st->order;
    out->rudder_order_valid = st->mode == AP_MODE_STANDBY ? 0 : 1;
    out->mode = st->mode;
    out->controller = st->point;
    out->heading_to_steer = st->hts;
    out->setpoint = fine_to_wire(sp);
    out->alarms = active; /* the condition alone; alarms_unacked: the unacknowledged ones */
    out->alarms_unacked = st->unacked;
    out->rudder_limit = st->rudder_limit;
    out->rudder_limit_exceeded = exceeded;
    out->off_heading_limit = st->off_heading_limit;
    out->off_heading_exceeded = offh;
    out->switches = st->switches;
    out->off_heading_delay = st->off_heading_delay;
    out->rot_preset = st->rot_preset;
    out->heading_error = err_wire;
    out->turn_mode = st->turn_mode;
    out->radius = st->radius;
    out->xte_limit = st->xte_limit;
    out->lookahead = st->nla;
    status = out->status;
    if (heading_ok) {
        status = (uint8_t)(status | AP_STATUS_HEADING_VALID);
    }
    if (st->stw_age <= cfg->stw_timeout) {
        status = (uint8_t)(status | AP_STATUS_SPEED_VALID);
    }
    if (st->rudder_age <= cfg->rudder_timeout) {
        status = (uint8_t)(status | AP_STATUS_RUDDER_VALID);
    }
    if (st->frozen != 0) {
        status = (uint8_t)(status | AP_STATUS_INTEGRATOR_FROZEN);
    }
    if (st->mode == AP_MODE_TURN || (st->mode == AP_MODE_NAV && st->ntr != 0)) {
        status = (uint8_t)(status | AP_STATUS_TURNING);
    }
    if (cfg->two_dof != 0) {
        status = (uint8_t)(status | AP_STATUS_TWO_DOF);
    }
    out->status = status;
}
