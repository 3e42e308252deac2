/* firmware/core/pid.py: the paper's law (law = 0), a discretised PID per working point with its setpoint
 * path (a ramp at the preset rate of turn and a prefilter: autopilot._setpoint_path, _shaped_setpoint). A unit
 * of the control core (ap_core_int.h). */
#include "ap_core_int.h"


/* add32(a, b) of the Python core where b is an int64 value (rshift_round of the integrator, |b| < 2^48):
 * the exact sum, saturated to int32 (the int64 sum cannot overflow: no add64 needed). */
static int32_t add32_64(int32_t a, int64_t b) { return ap_sat32((int64_t)a + b); }

static void pid_derivative(const ap_config_t *cfg, ap_state_t *st, int p, int32_t e)
{
    int32_t de = ap_sub32(e, st->e_prev);
    st->ed = ap_add32(ap_mul_shift32(st->ed, cfg->da_m[p], cfg->da_s[p]),
                      ap_mul_shift32(de, cfg->db_m[p], cfg->db_s[p]));
}

static void pid_bumpless(const ap_config_t *cfg, ap_state_t *st, int p, int32_t e)
{
    int64_t lim = ISCALE(FINE(st->rudder_limit));
    int32_t pterm = ap_mul_shift32(e, cfg->kp_m[p], cfg->kp_s[p]);
    int32_t dterm = ap_mul_shift32(st->ed, cfg->kd_m[p], cfg->kd_s[p]);
    st->integ = ap_clamp64s(ISCALE(ap_sub32(ap_sub32(st->u, pterm), dterm)), lim);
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
            inc = ap_rshift_round((int64_t)esum * cfg->ki_m[p], s); /* mul_shift64: the product is exact */
        } else {
            inc = ap_lshift64((int64_t)esum * cfg->ki_m[p], -s);
        }
        pre = ap_add32(add32_64(pterm, ap_round64(st->integ, AP_ISHIFT)), dterm); /* |integ| <= 2^43 */
        if (!((pre >= lim && inc > 0) || (pre <= -lim && inc < 0))) {
            int64_t ilim = ISCALE(lim);
            st->integ = ap_clamp64s(ap_add64(st->integ, inc), ilim);
        }
    }
    u = ap_add32(add32_64(pterm, ap_round64(st->integ, AP_ISHIFT)), dterm);
    st->u = ap_clamp32(u, -lim, lim);
    st->e_prev = e;
    return u;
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

/* One tick of the paper's law in AUTO/TURN (autopilot.step's law = 0 branch): the setpoint path, the PID,
 * the order; the mode TURN while the ramp moves. *e: the error (0 with the heading lost), *sp: the setpoint. */
int pid_step(const ap_config_t *cfg, ap_state_t *st, int heading_ok, int switched, int32_t *e, int32_t *sp)
{
    int exceeded = 0;
    setpoint_path(cfg, st);
    *sp = shaped_setpoint(cfg, st);
    if (heading_ok) {
        int p;
        int32_t u, lim;
        *e = diff_fine(*sp, FINE(st->heading));
        if (st->frozen != 0) {
            st->e_prev = *e;
            st->ed = 0;
            st->frozen = 0;
        }
        p = st->point;
        pid_derivative(cfg, st, p, *e);
        if (switched != 0 && cfg->bumpless != 0) {
            pid_bumpless(cfg, st, p, *e);
            u = pid_output(cfg, st, p, *e, 0);
        } else {
            u = pid_output(cfg, st, p, *e, 1);
        }
        lim = FINE(st->rudder_limit);
        if (u > lim || u < -lim) {
            exceeded = 1;
        }
        /* clamp(sat16(rshift_round(u, FINE_SHIFT)), -limit, limit): |u| <= FINE(rudder_limit), so the
         * rounded order is within the limit already (no saturation, no clamp) */
        st->order = (int16_t)ap_round32(st->u, AP_FINE_SHIFT);
    } else {
        /* heading lost (or frozen): integrator frozen, rudder to midships */
        st->frozen = 1;
        st->u = 0;
        st->order = 0;
    }
    if (st->ramp != FINE(st->hts)) {
        st->mode = AP_MODE_TURN;
    } else {
        st->mode = AP_MODE_AUTO;
    }
    return exceeded;
}
