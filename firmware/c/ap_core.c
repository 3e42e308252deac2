/* The autopilot firmware core: a line-by-line port of firmware/core/, bit-exact with it
 * (firmware/c/run-equivalence checks it on the host and on a Cortex-M4). This unit is autopilot.py (the
 * step: input ages, commands, speed scheduling (bank.py), supervision, outputs; reset and engage); the other
 * units are the Python core's other modules (ap_core_int.h): ap_angle.c, ap_pid.c (the paper's law),
 * ap_planned.c (the planned law), ap_track.c (NAV), ap_trial.c (TRIAL), ap_config.c, ap_fixed.c.
 *
 * Where the Python core computes with unbounded integers, the C port computes in a type wide enough for
 * the exact value (int64_t) and narrows only where the Python core saturates or where the value is known
 * to fit (comments say why). Integer only, no division on the tick's path except in the command
 * conversions the Python core also divides in (div_trunc), no loops over data (but the reset's zeroing of the
 * state record), no globals. */
#include "ap_core_int.h"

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
    /* lshift64(ts_ms, 19 + RAD_SHIFT): ts_ms < 2^16, no saturation */
    return ap_sat32(ap_div_trunc((int64_t)ts_ms * (INT64_C(1) << (19 + AP_RAD_SHIFT)), (int64_t)5 * radius));
}

AP_NOINLINE static int32_t delay_ticks(int32_t delay_ds, uint16_t ts_ms)
{
    int32_t t = ap_sat32(ap_div_trunc((int64_t)delay_ds * 100, ts_ms));
    if (t < 1) {
        return 1;
    }
    return t;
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
    st->integ = ISCALE(st->u);
    st->order = (int16_t)rud; /* |rud| <= rudder_limit <= rudder_max: an int16 */
    st->offh_ticks = 0;
    st->steer_model = st->u;
    st->steer_ticks = 0;
    planned_engage(cfg, st);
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
    case AP_CMD_SET_HEADING_STBD:
    case AP_CMD_SET_HEADING_PORT:
        if (autom) {
            int32_t h = ap_clamp32(arg, 0, AP_HEADING_FULL - 1);
            if (cfg->law != AP_LAW_PLANNED) {
                st->hts = (uint16_t)h; /* norm_wire(h) of 0..HEADING_FULL-1 is h: a direction ignored */
            } else if (cmd == AP_CMD_SET_HEADING) {
                planned_set_heading(st, h);
            } else {
                planned_set_heading_dir(st, h, cmd == AP_CMD_SET_HEADING_PORT ? 1 : 0);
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
            if (!ok || nav_engage(cfg, st) == 0) {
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
/* an input's age after this tick: 0 when fresh, else one more up to AGE_MAX */
uint16_t age_after(uint16_t age, uint8_t fresh)
{
    return (uint16_t)(fresh != 0 ? 0 : (age < AP_AGE_MAX ? age + 1 : age));
}

AP_SIZE_NOINLINE int32_t count_up(int32_t n) { return n < 0 ? 0 : (n < AP_COUNT_MAX ? n + 1 : AP_COUNT_MAX); }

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
        st->cand_ticks = (uint16_t)(st->cand_ticks + 1); /* below dwell_ticks (uint16) before: no saturation */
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

    /* 1. input ages (the core's own clock is the tick count) */
    if (in->heading_fresh != 0) {
        uint16_t h = (uint16_t)norm_wire(in->heading);
        if (h != st->heading) {
            moved = 1;
        }
        /* the rate of turn from the heading (planned law's fallback), from consecutive fresh samples */
        planned_heading_rate(st, diff_fine(FINE(h), FINE(st->heading)), st->heading_age <= 1 ? 1 : 0);
        st->heading = h;
    }
    st->heading_age = age_after(st->heading_age, in->heading_fresh);
    if (in->rot_fresh != 0) {
        st->rot = in->rot;
    }
    st->rot_age = age_after(st->rot_age, in->rot_fresh);
    if (in->stw_fresh != 0) {
        st->stw = in->stw;
    }
    st->stw_age = age_after(st->stw_age, in->stw_fresh);
    if (in->rudder_fresh != 0) {
        st->rudder = in->rudder;
    }
    st->rudder_age = age_after(st->rudder_age, in->rudder_fresh);
    nav_ages(cfg, in, st);
    /* frozen heading: no fresh sample moved for freeze_window ticks of a valid heading while the ship must
     * be turning; held until a fresh sample differs from the last one (freeze_ticks <= freeze_window) */
    if (moved != 0) {
        st->freeze_ticks = 0;
    } else if (st->freeze_ticks < cfg->freeze_window) {
        if (st->heading_age <= cfg->heading_timeout && turning(cfg, st) != 0) {
            st->freeze_ticks = (uint8_t)(st->freeze_ticks + 1); /* below freeze_window (uint8) */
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
    } else if (cfg->law == AP_LAW_PLANNED) {
        if (mode == AP_MODE_NAV) {
            active = (uint16_t)(active | nav_step(cfg, st, heading_ok));
        }
        exceeded = (uint8_t)planned_step(cfg, st, heading_ok);
        sp = st->pr;
        if (heading_ok) {
            e = diff_fine(sp, FINE(st->heading));
        }
        if (st->mode != AP_MODE_NAV) {
            if (st->rem != 0 || st->rr != 0) {
                st->mode = AP_MODE_TURN;
            } else {
                st->mode = AP_MODE_AUTO;
            }
        }
    } else {
        exceeded = (uint8_t)pid_step(cfg, st, heading_ok, switched, &e, &sp);
    }
    if (mode != AP_MODE_STANDBY && mode != AP_MODE_OVERRIDE && !heading_ok) { /* TRIAL and either law */
        active = (uint16_t)(active | AP_ALARM_HEADING_LOST);
        if (frozen_hdg) {
            active = (uint16_t)(active | AP_ALARM_HEADING_FROZEN);
        }
    }

    /* 6. supervision */
    err_wire = ap_round32(e, AP_FINE_SHIFT); /* |e| <= HALF_FINE */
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

