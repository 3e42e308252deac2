"""The autopilot task: ``reset(cfg, st, boot_alarms)`` once at boot, then ``step(cfg, st, inp, out)``.

Order of one tick: input ages -> operator command -> speed scheduling -> setpoint path -> control law ->
supervision (alarms) -> outputs. Integers only; every narrowing goes through ``fixed``.
"""

from __future__ import annotations

from .angle import diff_fine, fine_to_wire, norm_fine, norm_wire
from .bank import indicated_point
from .fixed import (
    abs32,
    add32,
    clamp,
    div_trunc,
    lshift64,
    mul_shift32,
    rshift_round,
    sat16,
    sat32,
    satu16,
    sub32,
)
from .io import (
    AGE_MAX,
    ALARM_HEADING_FROZEN,
    ALARM_HEADING_LOST,
    ALARM_OFF_HEADING,
    ALARM_SPEED_LOST,
    ALARM_STEERING_FAILURE,
    ALARM_TASK_OVERRUN,
    CMD_ACK,
    CMD_CHANGE_HEADING,
    CMD_ENGAGE,
    CMD_NAV,
    CMD_OVERRIDE_RUDDER,
    CMD_SET_HEADING,
    CMD_SET_HEADING_PORT,
    CMD_SET_HEADING_STBD,
    CMD_SET_LOOKAHEAD,
    CMD_SET_OFF_HEADING_DELAY,
    CMD_SET_OFF_HEADING_LIMIT,
    CMD_SET_RADIUS,
    CMD_SET_ROT,
    CMD_SET_RUDDER_LIMIT,
    CMD_SET_TURN_MODE,
    CMD_SET_XTE_LIMIT,
    CMD_STANDBY,
    CMD_TRIAL,
    COUNT_MAX,
    FINE_SHIFT,
    FREEZE_ROT,
    FREEZE_RUDDER,
    HEADING_FULL,
    HEADING_HALF,
    ISHIFT,
    LAW_PLANNED,
    MODE_AUTO,
    MODE_NAV,
    MODE_OVERRIDE,
    MODE_STANDBY,
    MODE_TRIAL,
    MODE_TURN,
    OFF_HEADING_MIN,
    RAD_SHIFT,
    RADIUS_MAX,
    RADIUS_MIN,
    RUDDER_LIMIT_MIN,
    STATUS_ENGAGE_REFUSED,
    STATUS_HEADING_VALID,
    STATUS_INTEGRATOR_FROZEN,
    STATUS_RUDDER_VALID,
    STATUS_SPEED_VALID,
    STATUS_TURNING,
    STATUS_TWO_DOF,
    TURN_RADIUS,
    TURN_RATE,
    Config,
    Inputs,
    Outputs,
    State,
)
from .pid import pid_bumpless, pid_derivative, pid_output
from .planned import change_heading, engage, heading_rate, planned_step, set_heading, set_heading_dir
from .track import ages as track_ages
from .track import engage_nav, event_alarms, leave_nav, position_ok, set_lookahead, set_xte_limit
from .track import step as track_step
from .trial import abort as trial_abort
from .trial import start as trial_start
from .trial import step as trial_step

ROT_MIN = 5585  # 3.125e-8 rad/s: 0.01 deg/s
ROT_MAX = 2792527  # 5 deg/s
OFF_HEADING_DELAY_MAX = 6000  # 0.1 s: 10 minutes


def _rot_step(rot: int, ts_ms: int) -> int:
    """Preset rate of turn (3.125e-8 rad/s) to fine units per tick: rot * Ts * 3.125e-8 / (1e-4 / 4096).

    = rot * ts_ms * 4 / 3125 (exact), truncated toward zero; at least 1.
    """
    step = sat32(div_trunc(rot * ts_ms * 4, 3125))
    if step < 1:
        return 1
    return step


def _rad_k(radius: int, ts_ms: int) -> int:
    """Radius turns: the reference rate per 0.01 m/s of speed through water, Q(RQ) fine per tick, times
    2**RAD_SHIFT: U/R rad/s = stw * 0.01 / R; per tick in Q(RQ) fine: stw * ts_ms * 2**19 / (5 R) (exact).
    Divides once per radius command (off the tick's path)."""
    return sat32(div_trunc(lshift64(ts_ms, 19 + RAD_SHIFT), 5 * radius))


def _delay_ticks(delay_ds: int, ts_ms: int) -> int:
    """A delay in 0.1 s to ticks (truncated), at least 1."""
    t = sat32(div_trunc(delay_ds * 100, ts_ms))
    if t < 1:
        return 1
    return t


def reset(cfg: Config, st: State, boot_alarms: int) -> None:
    """Boot: STANDBY, the default controller, runtime settings from ``cfg``, ``boot_alarms`` latched."""
    st.clear()  # STANDBY, every input aged out, no alarm, the integrator empty
    st.point = clamp(cfg.default_point, 0, cfg.n_points - 1)
    st.cand = st.point
    st.unacked = boot_alarms
    st.rudder_limit = clamp(cfg.rudder_limit, RUDDER_LIMIT_MIN, cfg.rudder_max)
    st.off_heading_limit = clamp(cfg.off_heading_limit, OFF_HEADING_MIN, HEADING_HALF)
    st.off_heading_delay = clamp(cfg.off_heading_delay, 0, OFF_HEADING_DELAY_MAX)
    st.offh_delay_ticks = _delay_ticks(st.off_heading_delay, cfg.ts_ms)
    st.rot_preset = clamp(cfg.rot_preset, ROT_MIN, ROT_MAX)
    st.rot_step = _rot_step(st.rot_preset, cfg.ts_ms)
    st.turn_mode = TURN_RADIUS if cfg.turn_mode == TURN_RADIUS else TURN_RATE
    st.radius = clamp(cfg.radius, RADIUS_MIN, RADIUS_MAX)
    st.rad_k = _rad_k(st.radius, cfg.ts_ms)
    set_xte_limit(st, cfg.xte_limit)
    set_lookahead(st, cfg.lookahead)


def _engage(cfg: Config, st: State) -> None:
    """STANDBY/OVERRIDE -> AUTO, bumpless: actual heading as the preset, integrator = present rudder."""
    st.mode = MODE_AUTO
    st.hts = st.heading
    st.ramp = st.heading << FINE_SHIFT
    st.pf = st.ramp
    st.e_prev = 0
    st.ed = 0
    st.frozen = 0
    rud = st.order
    if st.rudder_age <= cfg.rudder_timeout:
        rud = st.rudder
    lim = st.rudder_limit
    rud = clamp(rud, -lim, lim)
    st.u = rud << FINE_SHIFT
    st.integ = lshift64(st.u, ISHIFT)
    st.order = rud
    st.offh_ticks = 0
    st.steer_model = st.u
    st.steer_ticks = 0
    engage(cfg, st)


def _command(cfg: Config, st: State, cmd: int, arg: int, out: Outputs, heading_ok: bool) -> None:
    """Apply one operator command (validated and clamped here: the core never trusts its inputs)."""
    auto = st.mode == MODE_AUTO or st.mode == MODE_TURN or st.mode == MODE_NAV
    if st.mode == MODE_NAV and (cmd == CMD_ENGAGE or cmd == CMD_SET_HEADING or cmd == CMD_CHANGE_HEADING
                                or cmd == CMD_SET_HEADING_STBD or cmd == CMD_SET_HEADING_PORT):
        leave_nav(st)  # a heading order (or ENGAGE) in NAV: heading mode, the order applies below
        if cmd == CMD_ENGAGE:
            return
    if st.mode == MODE_TRIAL and (cmd == CMD_STANDBY or cmd == CMD_SET_HEADING or cmd == CMD_CHANGE_HEADING
                                  or cmd == CMD_TRIAL or cmd == CMD_SET_HEADING_STBD
                                  or cmd == CMD_SET_HEADING_PORT):
        trial_abort(st)  # a steering command ends the trial: midships, then STANDBY
        return
    if cmd == CMD_ENGAGE:
        if st.mode != MODE_AUTO and st.mode != MODE_TURN:
            if heading_ok:
                _engage(cfg, st)
            else:
                out.status = out.status | STATUS_ENGAGE_REFUSED
    elif cmd == CMD_STANDBY:
        st.mode = MODE_STANDBY
    elif cmd == CMD_SET_HEADING:
        if auto:
            if cfg.law == LAW_PLANNED:
                set_heading(st, clamp(arg, 0, HEADING_FULL - 1))
            else:
                st.hts = norm_wire(clamp(arg, 0, HEADING_FULL - 1))
    elif cmd == CMD_CHANGE_HEADING:
        if auto:
            if cfg.law == LAW_PLANNED:
                change_heading(st, clamp(arg, 1 - HEADING_HALF, HEADING_HALF - 1))
            else:
                st.hts = norm_wire(st.hts + clamp(arg, 1 - HEADING_HALF, HEADING_HALF - 1))
    elif cmd == CMD_SET_RUDDER_LIMIT:
        st.rudder_limit = clamp(arg, RUDDER_LIMIT_MIN, cfg.rudder_max)
        out.settings_dirty = 1
    elif cmd == CMD_SET_OFF_HEADING_LIMIT:
        st.off_heading_limit = clamp(arg, OFF_HEADING_MIN, HEADING_HALF)
        out.settings_dirty = 1
    elif cmd == CMD_OVERRIDE_RUDDER:
        st.mode = MODE_OVERRIDE
        st.order = clamp(arg, -cfg.rudder_max, cfg.rudder_max)
        st.u = st.order << FINE_SHIFT
    elif cmd == CMD_ACK:
        st.unacked = 0
        st.nev = 0
    elif cmd == CMD_SET_ROT:
        st.rot_preset = clamp(abs32(arg), ROT_MIN, ROT_MAX)
        st.rot_step = _rot_step(st.rot_preset, cfg.ts_ms)
        out.settings_dirty = 1
    elif cmd == CMD_SET_OFF_HEADING_DELAY:
        st.off_heading_delay = clamp(arg, 0, OFF_HEADING_DELAY_MAX)
        st.offh_delay_ticks = _delay_ticks(st.off_heading_delay, cfg.ts_ms)
        out.settings_dirty = 1
    elif cmd == CMD_TRIAL:
        if st.mode == MODE_AUTO and heading_ok:
            trial_start(cfg, st, arg)
    elif cmd == CMD_SET_HEADING_STBD or cmd == CMD_SET_HEADING_PORT:
        # an absolute heading with a commanded direction (the paper's law: the short way, as SET_HEADING)
        if auto:
            if cfg.law == LAW_PLANNED:
                set_heading_dir(st, clamp(arg, 0, HEADING_FULL - 1), 1 if cmd == CMD_SET_HEADING_PORT else 0)
            else:
                st.hts = norm_wire(clamp(arg, 0, HEADING_FULL - 1))
    elif cmd == CMD_SET_RADIUS:
        st.radius = clamp(abs32(arg), RADIUS_MIN, RADIUS_MAX)
        st.rad_k = _rad_k(st.radius, cfg.ts_ms)
        out.settings_dirty = 1
    elif cmd == CMD_SET_TURN_MODE:
        if arg == TURN_RATE or arg == TURN_RADIUS:
            st.turn_mode = arg
            out.settings_dirty = 1
    elif cmd == CMD_NAV:
        if st.mode != MODE_NAV:
            ok = heading_ok and position_ok(cfg, st) != 0 and cfg.law == LAW_PLANNED
            if ok and st.mode != MODE_AUTO and st.mode != MODE_TURN:
                _engage(cfg, st)  # from STANDBY / OVERRIDE / TRIAL: engage, then NAV
            if not ok or engage_nav(cfg, st) == 0:
                out.status = out.status | STATUS_ENGAGE_REFUSED
    elif cmd == CMD_SET_XTE_LIMIT:
        set_xte_limit(st, arg)
        out.settings_dirty = 1
    elif cmd == CMD_SET_LOOKAHEAD:
        set_lookahead(st, arg)
        out.settings_dirty = 1


def _schedule(cfg: Config, st: State) -> int:
    """Speed scheduling; returns 1 when the controller switched this tick."""
    if st.stw_age > cfg.stw_timeout:
        st.cand = st.point
        st.cand_ticks = 0
        return 0
    hyst = cfg.hyst
    if st.mode == MODE_STANDBY:
        hyst = 0
    c = indicated_point(cfg, st.point, st.stw, hyst)
    if c == st.point:
        st.cand = c
        st.cand_ticks = 0
        return 0
    if c == st.cand:
        st.cand_ticks = clamp(st.cand_ticks + 1, 0, COUNT_MAX)
    else:
        st.cand = c
        st.cand_ticks = 1
    if st.cand_ticks >= cfg.dwell_ticks or st.mode == MODE_STANDBY:
        st.point = c
        st.cand_ticks = 0
        st.switches = clamp(st.switches + 1, 0, COUNT_MAX)
        return 1
    return 0


def _setpoint_path(cfg: Config, st: State) -> None:
    """Heading to steer -> ramp at the preset rate of turn (capped by turning capability) -> prefilter."""
    target = st.hts << FINE_SHIFT
    p = st.point
    if cfg.two_dof == 0:
        st.ramp = target
        st.pf = target
        return
    step = st.rot_step
    cap = mul_shift32(st.rudder_limit, cfg.cap_m[p], cfg.cap_s[p])
    if cap > 0 and cap < step:
        step = cap
    d = diff_fine(target, st.ramp)
    if d > step:
        st.ramp = norm_fine(st.ramp + step)
    elif d < -step:
        st.ramp = norm_fine(st.ramp - step)
    else:
        st.ramp = target
    st.pf = norm_fine(st.pf + mul_shift32(diff_fine(st.ramp, st.pf), cfg.pf_m[p], cfg.pf_s[p]))


def _shaped_setpoint(cfg: Config, st: State) -> int:
    """The setpoint the loop follows: the prefilter's zero, sp = pf + c (ramp - pf) (fine, 0..FULL_FINE-1)."""
    p = st.point
    return norm_fine(st.pf + mul_shift32(diff_fine(st.ramp, st.pf), cfg.pz_m[p], cfg.pz_s[p]))


def _turning(cfg: Config, st: State) -> int:
    """1 when the ship must be turning: a valid |rate of turn| or |rudder feedback| above its threshold."""
    if st.rot_age <= cfg.heading_timeout and abs32(st.rot) > FREEZE_ROT:
        return 1
    if st.rudder_age <= cfg.rudder_timeout and abs32(st.rudder) > FREEZE_RUDDER:
        return 1
    return 0


def _steering_check(cfg: Config, st: State) -> int:
    """1 when the rudder feedback does not follow the order as fast as the slowest acceptable gear would."""
    if st.rudder_age > cfg.rudder_timeout:
        return 1
    order = st.order << FINE_SHIFT
    fb = st.rudder << FINE_SHIFT
    m = st.steer_model
    d = sub32(order, m)
    if d > cfg.steer_rate:
        m = add32(m, cfg.steer_rate)
    elif d < -cfg.steer_rate:
        m = sub32(m, cfg.steer_rate)
    else:
        m = order
    lag_fb = abs32(sub32(order, fb))
    lag_m = abs32(sub32(order, m))
    if lag_fb < lag_m:
        m = fb
        lag_m = lag_fb
    st.steer_model = m
    if lag_fb > add32(lag_m, cfg.steer_tol << FINE_SHIFT):
        st.steer_ticks = clamp(st.steer_ticks + 1, 0, COUNT_MAX)
    else:
        st.steer_ticks = 0
    if st.steer_ticks > cfg.steer_delay:
        return 1
    return 0


def step(cfg: Config, st: State, inp: Inputs, out: Outputs) -> None:
    """One control tick."""
    out.status = 0
    out.settings_dirty = 0

    # 1. input ages (the core's own clock is the tick count)
    moved = 0
    if inp.heading_fresh != 0:
        h = norm_wire(satu16(inp.heading))
        if h != st.heading:
            moved = 1
        # the rate of turn from the heading (planned law's fallback), from consecutive fresh samples only
        consecutive = 1 if st.heading_age <= 1 else 0
        heading_rate(st, diff_fine(h << FINE_SHIFT, st.heading << FINE_SHIFT), consecutive)
        st.heading = h
        st.heading_age = 0
    elif st.heading_age < AGE_MAX:
        st.heading_age = st.heading_age + 1
    if inp.rot_fresh != 0:
        st.rot = sat32(inp.rot)
        st.rot_age = 0
    elif st.rot_age < AGE_MAX:
        st.rot_age = st.rot_age + 1
    if inp.stw_fresh != 0:
        st.stw = satu16(inp.stw)
        st.stw_age = 0
    elif st.stw_age < AGE_MAX:
        st.stw_age = st.stw_age + 1
    if inp.rudder_fresh != 0:
        st.rudder = sat16(inp.rudder)
        st.rudder_age = 0
    elif st.rudder_age < AGE_MAX:
        st.rudder_age = st.rudder_age + 1
    track_ages(cfg, inp, st)
    # frozen heading: no fresh sample moved for freeze_window ticks of a valid heading while the ship must be
    # turning; held until a fresh sample differs from the last one (the rudder then goes to midships)
    if moved != 0:
        st.freeze_ticks = 0
    elif st.freeze_ticks < cfg.freeze_window:
        if st.heading_age <= cfg.heading_timeout and _turning(cfg, st) != 0:
            st.freeze_ticks = st.freeze_ticks + 1
        else:
            st.freeze_ticks = 0
    frozen_hdg = st.freeze_ticks >= cfg.freeze_window
    heading_ok = st.heading_age <= cfg.heading_timeout and st.freeze_ticks < cfg.freeze_window

    # 2. operator command
    if inp.cmd != 0:
        _command(cfg, st, inp.cmd, inp.cmd_arg, out, heading_ok)

    # 3. speed scheduling
    switched = _schedule(cfg, st)

    # 4-5. setpoint path and control law
    mode = st.mode
    active = 0
    exceeded = 0
    e = 0
    sp = st.pf
    if mode == MODE_STANDBY:
        if heading_ok:
            st.hts = st.heading
            st.ramp = st.heading << FINE_SHIFT
            st.pf = st.ramp
            st.pr = st.ramp
        st.integ = 0
        st.ed = 0
        st.e_prev = 0
        st.u = 0
        st.frozen = 0
        st.offh_ticks = 0
        st.steer_ticks = 0
        st.steer_model = st.rudder << FINE_SHIFT
        st.order = 0
    elif mode == MODE_OVERRIDE:
        st.integ = 0
        st.ed = 0
        st.offh_ticks = 0
    elif mode == MODE_TRIAL:
        e = trial_step(cfg, st, 1 if heading_ok else 0)
        sp = st.thdg << FINE_SHIFT
        st.offh_ticks = 0
        if not heading_ok:
            active = active | ALARM_HEADING_LOST
            if frozen_hdg:
                active = active | ALARM_HEADING_FROZEN
    elif cfg.law == LAW_PLANNED:
        if mode == MODE_NAV:
            active = active | track_step(cfg, st, 1 if heading_ok else 0)
        exceeded = planned_step(cfg, st, 1 if heading_ok else 0)
        sp = st.pr
        if heading_ok:
            e = diff_fine(sp, st.heading << FINE_SHIFT)
        else:
            active = active | ALARM_HEADING_LOST
            if frozen_hdg:
                active = active | ALARM_HEADING_FROZEN
        if st.mode != MODE_NAV:
            if st.rem != 0 or st.rr != 0:
                st.mode = MODE_TURN
            else:
                st.mode = MODE_AUTO
    else:
        _setpoint_path(cfg, st)
        sp = _shaped_setpoint(cfg, st)
        if heading_ok:
            e = diff_fine(sp, st.heading << FINE_SHIFT)
            if st.frozen != 0:
                st.e_prev = e
                st.ed = 0
                st.frozen = 0
            p = st.point
            pid_derivative(cfg, st, p, e)
            if switched != 0 and cfg.bumpless != 0:
                pid_bumpless(cfg, st, p, e)
                u = pid_output(cfg, st, p, e, 0)
            else:
                u = pid_output(cfg, st, p, e, 1)
            lim = st.rudder_limit << FINE_SHIFT
            if u > lim or u < -lim:
                exceeded = 1
            st.order = clamp(sat16(rshift_round(st.u, FINE_SHIFT)), -st.rudder_limit, st.rudder_limit)
        else:
            # heading lost (or frozen): integrator frozen, rudder to midships
            st.frozen = 1
            st.u = 0
            st.order = 0
            active = active | ALARM_HEADING_LOST
            if frozen_hdg:
                active = active | ALARM_HEADING_FROZEN
        if st.ramp != (st.hts << FINE_SHIFT):
            st.mode = MODE_TURN
        else:
            st.mode = MODE_AUTO

    # 6. supervision
    err_wire = rshift_round(e, FINE_SHIFT)
    offh = 0
    active = active | event_alarms(st)
    if st.mode == MODE_AUTO or st.mode == MODE_TURN or st.mode == MODE_NAV:
        if heading_ok and abs32(err_wire) > st.off_heading_limit:
            offh = 1
            st.offh_ticks = clamp(st.offh_ticks + 1, 0, COUNT_MAX)
        else:
            st.offh_ticks = 0
        if st.offh_ticks > st.offh_delay_ticks:
            active = active | ALARM_OFF_HEADING
        if st.stw_age > cfg.stw_timeout:
            active = active | ALARM_SPEED_LOST
    if st.mode != MODE_STANDBY:
        if _steering_check(cfg, st) != 0:
            active = active | ALARM_STEERING_FAILURE
    if inp.overrun != 0:
        active = active | ALARM_TASK_OVERRUN
    st.unacked = st.unacked | (active & ~st.active)
    st.active = active

    # 7. outputs
    out.rudder_order = st.order
    out.rudder_order_valid = 0 if st.mode == MODE_STANDBY else 1
    out.mode = st.mode
    out.controller = st.point
    out.heading_to_steer = st.hts
    out.setpoint = fine_to_wire(sp)
    out.alarms = active  # the condition alone (IEC 62288 / BAM: alarms_unacked says which are unacknowledged)
    out.alarms_unacked = st.unacked
    out.rudder_limit = st.rudder_limit
    out.rudder_limit_exceeded = exceeded
    out.off_heading_limit = st.off_heading_limit
    out.off_heading_exceeded = offh
    out.switches = st.switches
    out.off_heading_delay = st.off_heading_delay
    out.rot_preset = st.rot_preset
    out.heading_error = sat32(err_wire)
    out.turn_mode = st.turn_mode
    out.radius = st.radius
    out.xte_limit = st.xte_limit
    out.lookahead = st.nla
    status = out.status
    if heading_ok:
        status = status | STATUS_HEADING_VALID
    if st.stw_age <= cfg.stw_timeout:
        status = status | STATUS_SPEED_VALID
    if st.rudder_age <= cfg.rudder_timeout:
        status = status | STATUS_RUDDER_VALID
    if st.frozen != 0:
        status = status | STATUS_INTEGRATOR_FROZEN
    if st.mode == MODE_TURN or (st.mode == MODE_NAV and st.ntr != 0):
        status = status | STATUS_TURNING
    if cfg.two_dof != 0:
        status = status | STATUS_TWO_DOF
    out.status = status
