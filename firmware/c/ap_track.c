/* firmware/core/track.py: the NAV mode (track control): the line of sight to the plotter's track, the
 * wheel-over onto the next leg, the turn on the arc of the set radius. A unit of the control core
 * (ap_core_int.h); the planned law steers what it sets. */
#include "ap_core_int.h"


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

/* int32 quotient truncated toward zero, 0 for b == 0 (fixed.div_trunc on int32 operands; b > 0 here) */
static int32_t nav_div32(int32_t a, int32_t b)
{
    return b == 0 ? 0 : a / b;
}

/* the current along the leg from two fixes in a row, low-passed into st->nrt outside a NAV turn
   (track._along_current; btk, bwp, dwp: the fix's, clamped as nav_ages latches them) */
static void nav_along_current(const ap_config_t *cfg, ap_state_t *st, int32_t btk, int32_t bwp, int32_t dwp)
{
    int32_t ds, v, u, c;
    if (st->nav_age >= cfg->nav_timeout || st->nav_age >= AP_NCA_AGE_MAX || st->ntr != AP_NTR_TRACK ||
        st->stw == 0) {
        return;
    }
    if (btk != st->btk) {
        return;
    }
    ds = ap_clamp32(st->dwp - dwp, -AP_NCA_DS_MAX, AP_NCA_DS_MAX); /* 0..2^24 */
    /* |ds| 1000 2^8 <= 2^31 - 1; (nav_age + 1) ts_ms <= 2^8 2^16 */
    v = nav_div32(ds * (1000 << AP_NCA_Q), ((int32_t)st->nav_age + 1) * cfg->ts_ms);
    u = ap_mul_shift32(st->stw, nav_cos_q14((int32_t)st->heading - bwp), 14 - AP_NCA_Q);
    c = ap_sub32(v, u);
    if (ap_abs32(c) > AP_NCA_MAX) { /* a jump of the position or the waypoint, not a current */
        return;
    }
    /* |c|, |nrt| <= NCA_MAX outside a turn: the plain sum and rshift_round's (x + 2^(s-1)) >> s */
    st->nrt = st->nrt + ((c - st->nrt + (1 << (AP_NCA_SHIFT - 1))) >> AP_NCA_SHIFT);
}

void nav_ages(const ap_config_t *cfg, const ap_inputs_t *in, ap_state_t *st)
{
    if (in->xte_fresh != 0) {
        st->xte = ap_clamp32(in->xte, -AP_NAV_XMAX, AP_NAV_XMAX);
    }
    st->xte_age = age_after(st->xte_age, in->xte_fresh);
    if (in->nav_fresh != 0) {
        int32_t btk = ap_clamp32(in->btk, 0, AP_HEADING_FULL - 1), bwp = ap_clamp32(in->bwp, 0, AP_HEADING_FULL - 1);
        int32_t dwp = ap_clamp32(in->dwp, 0, AP_NAV_XMAX);
        nav_along_current(cfg, st, btk, bwp, dwp);
        st->btk = (uint16_t)btk;
        st->bwp = (uint16_t)bwp;
        st->dwp = dwp;
        st->bnx = (uint16_t)ap_clamp32(in->bnx, 0, AP_HEADING_FULL - 1);
        st->nxv = in->bnx_ok != 0 ? 1 : 0;
        st->narr = (uint8_t)(in->arrival & (AP_NAV_ARRIVAL | AP_NAV_PERPENDICULAR));
    }
    st->nav_age = age_after(st->nav_age, in->nav_fresh);
}

int nav_position_ok(const ap_config_t *cfg, const ap_state_t *st)
{
    return st->xte_age <= cfg->nav_timeout && st->nav_age <= cfg->nav_timeout;
}

void nav_set_xte_limit(ap_state_t *st, int32_t arg)
{
    st->xte_limit = (uint16_t)ap_clamp32(ap_abs32(arg), AP_XTE_LIMIT_MIN, AP_XTE_LIMIT_MAX);
}

void nav_set_lookahead(ap_state_t *st, int32_t arg)
{
    int32_t a = ap_abs32(arg);
    if (a != 0) {
        a = ap_clamp32(a, AP_NAV_LA_MIN, AP_LOOKAHEAD_MAX);
    }
    st->nla = (uint16_t)a;
}

/* CMD_NAV from AUTO/TURN (the caller engages first from STANDBY/OVERRIDE): 1 when NAV was entered
 * (track.engage_nav) */
int nav_engage(const ap_config_t *cfg, ap_state_t *st)
{
    if (cfg->law != AP_LAW_PLANNED || !nav_position_ok(cfg, st)) {
        return 0;
    }
    st->mode = AP_MODE_NAV;
    if (st->ntr == AP_NTR_TURN) { /* a turn left without nav_leave (STANDBY): nrt its rate, not the current */
        st->nrt = 0;
    }
    st->ntr = AP_NTR_TRACK;
    st->nbeta = 0;
    st->nev = 0;
    return 1;
}

void nav_leave(ap_state_t *st)
{
    st->mode = AP_MODE_AUTO;
    if (st->ntr == AP_NTR_TURN) {
        st->nrt = 0; /* from a turn: nrt is the current along the leg again, from the next fixes */
    }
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

/* the speed over the active point's, Q8, at most NAV_AQ_MAX (track._speed_q) */
static int32_t nav_speed_q(const ap_config_t *cfg, const ap_state_t *st)
{
    int32_t q = ((int32_t)st->stw << 8) / ((int32_t)cfg->us[st->point] | 1); /* stw 2^8 < 2^24 */
    return q > AP_NAV_AQ_MAX ? AP_NAV_AQ_MAX : q;
}

/* the reference's a_max at the speed: the active point's times (U / U_p)^2, at most its cap (track.amax_nav) */
static int32_t nav_amax(const ap_config_t *cfg, const ap_state_t *st)
{
    int p = st->point;
    int32_t q = nav_speed_q(cfg, st);
    int32_t a = ap_mul_shift32(ap_mul_shift32(st->rudder_limit, cfg->am_m[p], cfg->am_s[p]), q * q, 16);
    return a > cfg->ac[p] ? cfg->ac[p] : a;
}

/* half the time the reference builds the rate r up at amax, ticks (track.ramp_ticks) */
static int32_t nav_ramp_ticks(int32_t r, int32_t amax)
{
    return ap_clamp32(ap_abs32(r) / (ap_lshift32(amax, 1) | 1), 0, AP_NAV_RAMP_MAX); /* > 0: truncation */
}

/* 2 at the wheel-over point of the turn onto the next leg, 1 within NAV_WARN_S of it, else 0
   (track.wheel_over: eps = y - R (1 - cos a) against lead sin a, on the arc tangent to both legs) */
static int nav_wheel_over(const ap_config_t *cfg, ap_state_t *st, int32_t d)
{
    int32_t a = ap_abs32(d), s;
    int32_t y = nav_leg_xte(st, st->bnx);
    int32_t eps, eps2, ramp, lead, rs;
    if (a > AP_NAV_TURN_MAX) {
        a = AP_NAV_TURN_MAX;
    }
    s = nav_sin_q14(a);
    if (d < 0) {
        y = -y;
    }
    eps = ap_sub32(y, ap_mul_shift32((int32_t)st->radius * (16384 - nav_cos_q14(a)), 100, 14));
    rs = ap_mul_shift32(st->stw, st->rad_k, AP_RAD_SHIFT);
    /* the rate the reference builds up: U/R, or its rate at the rudder limit (track.rmax_nav) */
    eps2 = ap_mul_shift32(ap_mul_shift32(st->rudder_limit, cfg->rm_m[st->point], cfg->rm_s[st->point]),
                          nav_speed_q(cfg, st), 8);
    if (eps2 < rs) {
        rs = eps2;
    }
    ramp = nav_ramp_ticks(rs, nav_amax(cfg, st));
    /* cm: stw * nld < 2^26; (stw * ramp >> 10) * (ts * 1049 >> 10) < 2^19 * 2^10: the sum fits int32 */
    lead = (int32_t)st->stw * cfg->nld[st->point] + (((int32_t)st->stw * ramp) >> 10) * (((int32_t)cfg->ts_ms * 1049) >> 10);
    if (eps <= ap_mul_shift32(lead, s, 14)) {
        /* the turn's end aimed inside by phi lead / 2 (track.wheel_over) */
        eps = ap_mul_shift32(lead, ap_mul_shift32(rs, ramp * AP_NAV_BK, AP_RQ + 16), 26); /* >= 0 */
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

/* the along-track current over the speed through the water, 0.0001 rad within +-nbmax (track.along_ratio) */
static int32_t nav_along_ratio(const ap_config_t *cfg, const ap_state_t *st)
{
    int32_t lim = cfg->nbmax >> AP_FINE_SHIFT;
    int32_t c = ap_clamp32(st->nrt, -AP_NCA_MAX, AP_NCA_MAX);
    return ap_clamp32(c * 625 / (((int32_t)st->stw | 1) * 16), -lim, lim); /* |c| 625 < 2^27, divisor > 0 */
}

/* the crab angle (fine, within +-nbmax) the new leg needs, d (wire) from the old one: the old leg's crab
   across it (nbo) at cos d, the current along it over U (nbeta in a turn) at sin d (track._crab_onto_new) */
static int32_t nav_crab_onto_new(const ap_config_t *cfg, const ap_state_t *st, int32_t d)
{
    /* |nbo 2^16| < 2^23, |nbeta| <= nbmax (< 2^26): the plain sum */
    return ap_clamp32(ap_mul_shift32((int32_t)st->nbo * (1 << (AP_FINE_SHIFT + 4)), nav_cos_q14(d), 14) +
                          ap_mul_shift32(st->nbeta, nav_sin_q14(d), 14),
                      -cfg->nbmax, cfg->nbmax);
}

/* the NAV turn's rate on the arc tangent to both legs (track.turn_step) */
static void nav_turn_step(const ap_config_t *cfg, ap_state_t *st)
{
    int32_t rs = ap_mul_shift32(st->stw, st->rad_k, AP_RAD_SHIFT);
    int32_t y, crab, yd, eps, corr, phi, dr, c;
    if (st->nrt == 0) { /* the reference still building its rate up (at U/R) */
        if (ap_abs32(st->rr) >= rs - (rs >> 4)) {
            st->nrt = rs;
        }
        return;
    }
    y = nav_new_leg_xte(st);
    /* the ship's drift angle on the arc, NAV_SLIP / 1000 L / R (0.0001 rad; a constant of the turn) */
    dr = (int32_t)cfg->nl0[st->point] * AP_NAV_SLIP * 10 / ((int32_t)st->radius | 1); /* > 0: truncation */
    if (st->rem < 0) { /* a turn to port */
        y = -y;
        dr = -dr;
    }
    /* the crab: the old leg's current across (nbo) and along it (nbeta in the turn) resolved at the angle turned, and
       the drift angle */
    phi = (int32_t)st->heading - st->nob;
    /* the old leg's current at phi as nav_crab_onto_new resolves it (fine, within nbmax), then wire: |dr| < 2^20 */
    crab = (nav_crab_onto_new(cfg, st, phi) >> AP_FINE_SHIFT) + dr;
    c = nav_cos_q14((int32_t)st->ntk - st->heading + crab); /* of the course still to turn */
    yd = ap_add32(ap_mul_shift32((int32_t)st->radius * (16384 - c), 100, 14), st->nbk * 100);
    eps = ap_sub32(y, yd); /* |y| <= 2^24, yd < 2^23: within nav_atan2's rounds */
    corr = nav_atan2(eps, nav_lookahead(cfg, st));
    if (c > AP_NAV_ARC_COS) { /* the turn's last 30 deg: the gain 2^NAV_ARC_LOW times (|corr| < 2^27) */
        corr = corr * (1 << AP_NAV_ARC_LOW);
    }
    /* within U/R / 4 .. 4 U/R (the reference caps it at the rudder limit's rate) */
    st->nrt = ap_clamp32(ap_sub32(rs, ap_mul_shift32(rs, corr, AP_NAV_ARC_SHIFT)), rs >> AP_NAV_ARC_MIN_SHIFT,
                         ap_lshift32(rs, AP_NAV_ARC_MIN_SHIFT));
}

uint16_t nav_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok)
{
    uint16_t al = 0;
    int32_t d;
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
            st->nbeta = nav_crab_onto_new(cfg, st, (int32_t)st->ntk - st->nob); /* the integral on the new leg */
            st->nrt = 0; /* the current along the new leg: from its first fixes */
        } else if (st->nav_age == 0) {
            nav_turn_step(cfg, st); /* with each fix the plotter sends */
        }
    } else if (st->ntr == AP_NTR_TRACK && st->nxv != 0 && ap_abs32(d = nav_diff_wire(st->bnx, st->btk)) >= AP_NAV_TURN_MIN) {
        int w = nav_wheel_over(cfg, st, d);
        if (w == 2) {
            st->ntr = AP_NTR_TURN;
            st->ntk = st->bnx;
            /* the integral onto the new leg: the current seen on the old leg across it (its crab) and along
               it (nrt / U), projected on it; during the turn nbeta holds the along part */
            st->nbo = (int8_t)ap_clamp32(st->nbeta >> (AP_FINE_SHIFT + 4), -127, 127);
            st->nob = st->btk;
            st->nbeta = ap_lshift32(nav_along_ratio(cfg, st), AP_FINE_SHIFT);
            /* the turn onto the new leg's bearing plus the crab it needs there */
            planned_set_heading_dir(st, fine_to_wire(norm_fine(ap_add32(FINE(st->bnx), nav_crab_onto_new(cfg, st, d)))),
                                    d < 0 ? 1 : 0);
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
            } else { /* not sequenced yet: aimed NAV_AFTER beyond the new leg (track.step) */
                e = e + (nav_diff_wire(st->ntk, st->nob) > 0 ? AP_NAV_AFTER : -AP_NAV_AFTER);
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

uint16_t nav_event_alarms(const ap_state_t *st)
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

