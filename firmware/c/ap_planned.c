/* firmware/core/planned.py: the planned law (law = 1, the default): the turn planned as a reference within
 * what the ship can do, Nomoto feedforward, feedback damped with the measured rate of turn, the weather helm
 * in the earth frame, the sea law (weather = auto). A unit of the control core (ap_core_int.h). */
#include "ap_core_int.h"


/* A relative change: added to the angle still to turn, in its own direction (|rem| <= REM_MAX). */
void planned_change_heading(ap_state_t *st, int32_t arg)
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
void planned_set_heading(ap_state_t *st, int32_t hts)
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
    inc = ap_clamp64s(inc, ilim);
    st->wn = ap_clamp64s(st->wn + helm_mul(inc, c), ilim);
    st->we = ap_clamp64s(st->we + helm_mul(inc, s), ilim);
}

static void planned_helm_seed(ap_state_t *st)
{
    int32_t ph = heading_phase(st->heading);
    st->wn = helm_mul(st->integ, sin_q14((ph + 16384) & 65535));
    st->we = helm_mul(st->integ, sin_q14(ph));
}

/* An absolute heading reached turning the named way (port = 0: starboard, 1: port), the long way if need be. */
void planned_set_heading_dir(ap_state_t *st, int32_t hts, int port)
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

void planned_engage(const ap_config_t *cfg, ap_state_t *st)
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

void planned_heading_rate(ap_state_t *st, int32_t moved_fine, int fresh)
{
    if (fresh != 0) {
        st->hr = ap_add32(st->hr, (int32_t)ap_round64(ap_sub32(ap_lshift32(moved_fine, AP_RQ), st->hr), 3));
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
        int s = hold != 0 ? AP_HOLD_SHIFT : 0; /* waiting: down to the ship's rate faster */
        dv = ap_clamp32(gap >> s, -amax, amax) * (1 << s); /* arithmetic >> (ap_fixed.h); |dv| < 2^31 */
    }
    if (hold != 0 && ((dv > 0 && rr >= 0) || (dv < 0 && rr <= 0))) {
        dv = 0;
    }
    nr = ap_add32(rr, dv);
    stepf = (int32_t)ap_round64(nr, AP_RQ);
    if ((rem > 0 && stepf >= rem) || (rem < 0 && stepf <= rem) || (rem == 0 && ap_abs32(nr) <= amax)) {
        st->pr = norm_fine(st->pr + rem); /* arrived; |rem| <= REM_MAX = one turn */
        st->rem = 0;
        nr = 0;
    } else {
        st->pr = norm_fine(st->pr + stepf); /* |stepf| < 2^24 */
        st->rem = ap_sub32(rem, stepf);
    }
    st->rr = nr;
    if (hold != 0) {
        rr = nr; /* waiting: no acceleration feedforward */
    }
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
        st->wdb = ap_add32(st->wdb, (int32_t)ap_round64(ap_sub32(ap_abs32(ap_sub32(st->sr, st->sr2)), st->wdb),
                                                             AP_WDB_SHIFT));
    }
    st->se = ap_add32(st->se, ap_mul_shift32(ap_sub32(e, st->se), cfg->sw_m, cfg->sw_s));
    w = ap_clamp32(ap_mul_shift32(ap_sub32(st->wdb, cfg->sa0), cfg->sag_m, cfg->sag_s), 0, 256);
    k = ap_clamp32(ap_mul_shift32(ap_sub32(cfg->se2, ap_abs32(st->se)), cfg->seg_m, cfg->seg_s), 0, 256);
    return ap_round32(w * k, 8); /* w, k <= 256 */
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

/* the sea law's wave filter on st->fb (change 19 at seaway): a 2nd-order low-pass with a notch zero in the wave
 * band, y = LP + (w_p / w_z)^2 HP of a state variable filter (fb2 its low-pass, fb3 its band-pass) */
/* mul_shift32(a, m, AP_NOTCH_SHIFT) with the constant shift (bit for bit the same; one copy: flash) */
AP_SIZE_NOINLINE static int32_t notch_mul(int32_t a, int32_t m)
{
    return ap_sat32(ap_asr64((int64_t)a * m + (INT64_C(1) << (AP_NOTCH_SHIFT - 1)), AP_NOTCH_SHIFT));
}

static int32_t planned_wave_filter(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t lp = ap_add32(st->fb2, notch_mul(st->fb3, cfg->nf));
    int32_t hp = ap_sub32(ap_sub32(st->fb, lp), notch_mul(st->fb3, cfg->nq));
    st->fb3 = ap_add32(st->fb3, notch_mul(hp, cfg->nf));
    st->fb2 = lp;
    return ap_add32(lp, notch_mul(hp, cfg->ng));
}

/* One tick of the planned law in AUTO/TURN; sets st->u and st->order. Returns 1 when clamped. */
int planned_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok)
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
            raw = ap_add32(raw, (int32_t)ap_round64((int64_t)ap_sub32(raws, raw) * w, 8)); /* < 2^40 */
        }
        st->fb = ap_add32(st->fb, ap_mul_shift32(ap_sub32(raw, st->fb), cfg->wf_m, cfg->wf_s));
        /* the sea law's wave filter (a low-pass with a notch in the wave band), blended in by the sea weight */
        /* (run with the automatic setting only, as the detector) */
        fb = st->fb;
        if (cfg->weather >= AP_WEATHER_AUTO) {
            int32_t wfb = planned_wave_filter(cfg, st);
            fb = ap_add32(fb, (int32_t)ap_round64((int64_t)ap_sub32(wfb, fb) * w, 8)); /* < 2^40 */
        }
        ilim = ISCALE(lim);
        /* the weather helm follows the heading: fixed in the earth frame, resolved at the heading */
        ph = heading_phase(st->heading);
        hc = sin_q14((ph + 16384) & 65535);
        hs = sin_q14(ph);
        st->integ = ap_clamp64s(planned_helm_at(st, hc, hs), ilim);
        /* sat32(rshift_round(integ, ISHIFT)): |integ| <= ilim < 2^44, the rounded value fits int32 */
        pre = ap_add32(ap_add32(ff, fb), (int32_t)ap_round64(st->integ, AP_ISHIFT));
        if (turning_ref == 0) {
            int s = (int)cfg->gi_s[p] - AP_ISHIFT;
            int64_t inc;
            if (s >= 0) {
                inc = ap_rshift_round((int64_t)e * cfg->gi_m[p], s); /* mul_shift64: the product is exact */
            } else {
                inc = ap_lshift64((int64_t)e * cfg->gi_m[p], -s);
            }
            if (!((pre >= lim && inc > 0) || (pre <= -lim && inc < 0))) {
                planned_helm_add(st, hc, hs, inc, ilim);
                st->integ = ap_clamp64s(planned_helm_at(st, hc, hs), ilim);
            }
            if (w > 0) {
                /* the weather helm pulled towards the helm observer's, by the sea weight (at this heading) */
                int32_t dh = ap_sub32(helm, (int32_t)ap_round64(st->integ, AP_ISHIFT));
                /* lshift64: |dh w| < 2^40, shifted by ISHIFT - PULL_SHIFT = 1: no saturation */
                planned_helm_add(st, hc, hs, (int64_t)dh * w * (1 << (AP_ISHIFT - AP_PULL_SHIFT)), ilim);
                st->integ = ap_clamp64s(planned_helm_at(st, hc, hs), ilim);
            }
        }
        target = ap_add32(ap_add32(ff, fb), (int32_t)ap_round64(st->integ, AP_ISHIFT));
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
    /* clamp(sat16(rshift_round(u, FINE_SHIFT)), -limit, limit): |u| <= FINE(rudder_limit) just above, so the
     * rounded order is within the limit already (no saturation, no clamp) */
    st->order = (int16_t)ap_round32(st->u, AP_FINE_SHIFT);
    return exceeded;
}

