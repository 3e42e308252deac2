"""NAV mode (issue 19): track control, the route as a chart plotter sends it, turned into a heading to steer.

The plotter's inputs (``Inputs.xte`` ... ``Inputs.arrival``, wire units of 129283 / 129284) are aged here like
the other inputs (``ages``). Per tick in MODE_NAV (``step``, before the planned law):

1. Position lost (the cross-track error or the navigation data older than ``cfg.nav_timeout``): back to
   heading mode (MODE_AUTO) holding the heading the reference steers, ALARM_POSITION_LOST until acknowledged.
2. Track keeping: integral line of sight. The lookahead ``D = nl0[p] + U nlt[p]`` (m and s per working point:
   ship lengths and a time at speed; the operator's lookahead replaces it when set), the heading to steer
   ``psi_d = track bearing - atan2(xte, D) + beta`` (the angle by CORDIC: 16 rounds of shifts and adds, no
   division), the correction capped at ``NAV_LOS_MAX``; ``beta`` the integral of the cross-track error
   against current and wind (``ni`` per point, tuned for a double pole at sqrt(U ki)), integrated only
   within ``|xte| < D / 2`` and clamped to ``cfg.nbmax`` (anti-windup). The heading to steer is handed to the
   planned law (``planned.set_heading``) when it moves by ``NAV_STEP`` or more (the reference rests between).
3. Turns, when the next leg's bearing is known: the along-track distance to the waypoint ``dist cos(bwp -
   btk)``; the wheel-over point ``R tan(a/2) + U lead`` before it (a = the course change, R the preset
   radius, ``lead`` per point), tested without a division as ``(along - U lead)(1 + cos a) <= R sin a``;
   the early course-change warning one minute before it (ALARM_COURSE_CHANGE), the wheel-over alarm from it
   (ALARM_WHEEL_OVER, while the turn lasts). The turn: the planned law turns to the next leg's bearing, in
   the turn's direction, at the rate U / R (radius turns, ``planned.turn_rate``); it ends when the reference
   has arrived and the plotter's track is the new leg (within ``NAV_LEG_TOL``).
4. End of track (arrival circle entered or perpendicular passed, no next leg): MODE_AUTO on the track's
   bearing, ALARM_END_OF_TRACK until acknowledged.
5. Alarms while in NAV: cross-track error beyond the operator's limit, course difference (heading - track
   bearing beyond ``cfg.ncdl`` while not turning), low speed (below ``cfg.numin``).
"""

from __future__ import annotations

from .angle import diff_fine, fine_to_wire, heading_phase, norm_fine, sin_q14
from .fixed import abs32, add32, clamp, mul_shift32, sub32
from .io import (
    AGE_MAX,
    ALARM_COURSE_CHANGE,
    ALARM_COURSE_DIFF,
    ALARM_END_OF_TRACK,
    ALARM_LOW_SPEED,
    ALARM_POSITION_LOST,
    ALARM_WHEEL_OVER,
    ALARM_XTE,
    FINE_SHIFT,
    HEADING_FULL,
    HEADING_HALF,
    LAW_PLANNED,
    LOOKAHEAD_MAX,
    MODE_AUTO,
    MODE_NAV,
    NAV_ARRIVAL,
    NAV_PERPENDICULAR,
    RAD_SHIFT,
    XTE_LIMIT_MAX,
    XTE_LIMIT_MIN,
    Config,
    Inputs,
    State,
)
from .planned import at_speed, set_heading, set_heading_dir, speed_segment

# atan(2**-i), i = 0..15, fine units (0.0001 rad / 4096); C: ap_core.c nav_atan_table
ATAN_FINE = (
    32169909, 18991006, 10034326, 5093581, 2556674, 1279584, 639948, 319993, 159999, 80000, 40000, 20000,
    10000, 5000, 2500, 1250,
)
NAV_CORDIC = 12  # CORDIC rounds (the last angle 2.4e-4 rad: the heading to steer is in 1e-4 rad steps)
NAV_XMAX = 1 << 24  # cm: the cross-track error and the lookahead the CORDIC takes (168 km)
NAV_LOS_MAX = 10472 << FINE_SHIFT  # fine: the line of sight's correction at most 60 deg off the track
NAV_STEP = 17  # 0.0001 rad (0.1 deg): the heading to steer handed on when it moved this much
NAV_LEG_TOL = 1745  # 0.0001 rad (10 deg): the plotter's track is the turn's new leg within this
NAV_WARN_S = 60  # s: the early course-change warning this long before the wheel-over point
NAV_TURN_MAX = 26180  # 0.0001 rad (150 deg): the wheel-over point of a larger course change as for this
NAV_TURN_MIN = 175  # 0.0001 rad (1 deg): a smaller course change is left to the line of sight
NAV_DMIN = 1000  # cm: the smallest lookahead (10 m)
NAV_LA_MIN = 10  # m: the smallest lookahead the operator sets
NAV_AMAX = 1 << 22  # cm: the along-track distance the wheel-over test takes (42 km: no turn beyond)
NAV_BAND_SHIFT = 3  # the cross-track integral integrates within |xte| < lookahead / 2**NAV_BAND_SHIFT
# State.nev: the event alarms that stay raised until acknowledged (or NAV engaged again)
NEV_END = 1
NEV_LOST = 2
NTR_TRACK = 0  # State.ntr: keeping the track
NTR_TURN = 1  # turning onto the next leg
NTR_AFTER = 2  # the turn done, the plotter not yet on the new leg: the new leg from the waypoint's geometry


def atan2_fine(y: int, x: int) -> int:
    """atan(y / x) in fine units for NAV_DMIN <= x <= NAV_XMAX, |y| <= NAV_XMAX (CORDIC, vectoring mode, on
    x and y times 16 (below 2**28 * 1.65: no int32 overflow); |error| < 5e-4 rad)."""
    x = x * 16
    y = y * 16
    z = 0
    i = 0
    while i < NAV_CORDIC:
        if y > 0:
            nx = x + (y >> i)
            y = y - (x >> i)
            z = z + ATAN_FINE[i]
        else:
            nx = x - (y >> i)
            y = y + (x >> i)
            z = z - ATAN_FINE[i]
        x = nx
        i = i + 1
    return z


def _cos_q14_wire(a: int) -> int:
    """cos of a wire angle (0..HEADING_FULL-1 or signed within a half turn), Q14."""
    if a < 0:
        a = a + HEADING_FULL
    return sin_q14((heading_phase(a) + 16384) & 65535)


def _sin_q14_wire(a: int) -> int:
    """sin of a wire angle (0..HEADING_FULL-1 or signed within a half turn), Q14."""
    if a < 0:
        a = a + HEADING_FULL
    return sin_q14(heading_phase(a))


def _diff_wire(a: int, b: int) -> int:
    """Shortest signed difference of two wire headings, in (-HALF, HALF]."""
    d = a - b
    if d > HEADING_HALF:
        return d - HEADING_FULL
    if d <= -HEADING_HALF:
        return d + HEADING_FULL
    return d


def ages(inp: Inputs, st: State) -> None:
    """The track inputs: latched when fresh (clamped to their ranges), aged otherwise."""
    if inp.xte_fresh != 0:
        st.xte = clamp(inp.xte, -NAV_XMAX, NAV_XMAX)
        st.xte_age = 0
    elif st.xte_age < AGE_MAX:
        st.xte_age = st.xte_age + 1
    if inp.nav_fresh != 0:
        st.btk = clamp(inp.btk, 0, HEADING_FULL - 1)
        st.bwp = clamp(inp.bwp, 0, HEADING_FULL - 1)
        st.dwp = clamp(inp.dwp, 0, NAV_XMAX)
        st.bnx = clamp(inp.bnx, 0, HEADING_FULL - 1)
        st.nxv = 1 if inp.bnx_ok != 0 else 0
        st.narr = inp.arrival & (NAV_ARRIVAL | NAV_PERPENDICULAR)
        st.nav_age = 0
    elif st.nav_age < AGE_MAX:
        st.nav_age = st.nav_age + 1


def position_ok(cfg: Config, st: State) -> int:
    """1 when both the cross-track error and the navigation data are fresh enough to steer by."""
    if st.xte_age <= cfg.nav_timeout and st.nav_age <= cfg.nav_timeout:
        return 1
    return 0


def set_xte_limit(st: State, arg: int) -> None:
    st.xte_limit = clamp(abs32(arg), XTE_LIMIT_MIN, XTE_LIMIT_MAX)


def set_lookahead(st: State, arg: int) -> None:
    """The operator's lookahead, m (0: the automatic one of the working point)."""
    a = abs32(arg)
    if a != 0:
        a = clamp(a, NAV_LA_MIN, LOOKAHEAD_MAX)
    st.nla = a


def engage_nav(cfg: Config, st: State) -> int:
    """CMD_NAV from AUTO/TURN (the caller engages first from STANDBY/OVERRIDE): 1 when NAV was entered."""
    if cfg.law != LAW_PLANNED or position_ok(cfg, st) == 0:
        return 0
    st.mode = MODE_NAV
    st.ntr = NTR_TRACK
    st.nbeta = 0
    st.nev = 0
    return 1


def leave_nav(st: State) -> None:
    """NAV -> AUTO, holding what the reference steers now."""
    st.mode = MODE_AUTO
    st.ntr = NTR_TRACK


def _lookahead(cfg: Config, st: State) -> int:
    """The lookahead, cm: the operator's, or the working point's ship-length part plus speed times time."""
    if st.nla != 0:
        return st.nla * 100
    p = st.point
    return clamp(cfg.nl0[p] * 100 + st.stw * cfg.nlt[p], NAV_DMIN, NAV_XMAX)


def turn_rate_nav(cfg: Config, st: State) -> int:
    """The rate the NAV turn will have, Q(RQ) fine per tick: U / R at the preset radius, capped by the rate
    the rudder limit gives at this speed (the planned law's r_max): the radius the ship can really make."""
    rs = mul_shift32(st.stw, st.rad_k, RAD_SHIFT)
    rmax = at_speed(st.rudder_limit, cfg.rm_m, cfg.rm_s, speed_segment(cfg, st))
    if rmax < rs:
        rs = rmax
    if rs < 1:
        rs = 1
    return rs


def wheel_over(cfg: Config, st: State) -> int:
    """2 when the ship is at the wheel-over point of the turn onto the next leg, 1 within NAV_WARN_S of it.

    The wheel-over distance before the waypoint is ``(U / r) tan(a / 2) + U lead``, a the course change, r the
    turn's rate; with tan(a/2) = sin a / (1 + cos a) and r in rad/s = r_q / (2**20 * 10 * ts_ms) (Q(RQ) fine
    per tick), the test ``(along - U lead) (1 + cos a) r_q <= stw sin a 2**20 10 ts_ms`` multiplies only; both
    sides divided by 2**22 (``(1 + cos a)`` in Q14 and ``r_q >> 8``) so that no product can overflow int64
    (|along - lead| < 2**34, 2 * 2**23; stw sin a 10 ts_ms < 2**45): plain products, no saturation."""
    a = abs32(_diff_wire(st.bnx, st.btk))
    if a > NAV_TURN_MAX:
        a = NAV_TURN_MAX
    along = clamp(mul_shift32(st.dwp, _cos_q14_wire(_diff_wire(st.bwp, st.btk)), 14), -NAV_AMAX, NAV_AMAX)
    lead = st.stw * cfg.nld[st.point]  # cm
    c1 = 16384 + _cos_q14_wire(a)
    r = turn_rate_nav(cfg, st) >> 8
    if r < 1:
        r = 1
    rhs = (st.stw * _sin_q14_wire(a) * (cfg.ts_ms * 10)) >> 2
    if (((along - lead) * c1) >> 14) * r <= rhs:
        return 2
    if (((along - lead - st.stw * NAV_WARN_S) * c1) >> 14) * r <= rhs:
        return 1
    return 0


def step(cfg: Config, st: State, heading_ok: int) -> int:
    """One tick of NAV mode (MODE_NAV, the planned law); returns the alarm bits of the conditions now."""
    al = 0
    if position_ok(cfg, st) == 0:
        leave_nav(st)
        st.nev = st.nev | NEV_LOST
        set_heading(st, st.hts)
        return al
    if (st.narr & (NAV_ARRIVAL | NAV_PERPENDICULAR)) != 0 and st.nxv == 0 and st.ntr != NTR_TURN:
        leave_nav(st)
        st.nev = st.nev | NEV_END
        set_heading(st, st.btk)
        return al
    if st.ntr == NTR_TURN:
        al = al | ALARM_WHEEL_OVER
        if st.rem == 0 and st.rr == 0:
            st.ntr = NTR_AFTER  # the turn is done: the new leg, by the plotter's track when it has switched
    elif st.ntr == NTR_TRACK and st.nxv != 0 and abs32(_diff_wire(st.bnx, st.btk)) >= NAV_TURN_MIN:
        w = wheel_over(cfg, st)
        if w == 2:
            d = _diff_wire(st.bnx, st.btk)
            st.ntr = NTR_TURN
            st.ntk = st.bnx
            # the integral onto the new leg: the cross current seen on the old leg, projected on the new one
            st.nbeta = mul_shift32(st.nbeta, _cos_q14_wire(d), 14)
            set_heading_dir(st, st.bnx, 1 if d < 0 else 0)
            al = al | ALARM_WHEEL_OVER
        elif w == 1:
            al = al | ALARM_COURSE_CHANGE
    if st.ntr == NTR_AFTER and abs32(_diff_wire(st.btk, st.ntk)) < NAV_LEG_TOL:
        st.ntr = NTR_TRACK
    if st.ntr != NTR_TURN:
        bt = st.btk
        e = st.xte
        if st.ntr == NTR_AFTER:
            # the plotter is still on the old leg: the new leg through its waypoint, from bearing and distance
            bt = st.ntk
            e = mul_shift32(st.dwp, _sin_q14_wire(_diff_wire(st.ntk, st.bwp)), 14)
        dl = _lookahead(cfg, st)
        corr = clamp(atan2_fine(e, dl), -NAV_LOS_MAX, NAV_LOS_MAX)
        if heading_ok != 0 and abs32(e) < (dl >> NAV_BAND_SHIFT):
            p = st.point
            st.nbeta = clamp(sub32(st.nbeta, mul_shift32(e, cfg.ni_m[p], cfg.ni_s[p])), -cfg.nbmax, cfg.nbmax)
        h = fine_to_wire(norm_fine(add32(sub32(bt << FINE_SHIFT, corr), st.nbeta)))
        if abs32(_diff_wire(h, st.hts)) >= NAV_STEP:
            set_heading(st, h)
        if heading_ok != 0 and abs32(diff_fine(st.heading << FINE_SHIFT, bt << FINE_SHIFT)) > (
                cfg.ncdl << FINE_SHIFT):
            al = al | ALARM_COURSE_DIFF
    if abs32(st.xte) > st.xte_limit * 100:
        al = al | ALARM_XTE
    if st.stw < cfg.numin:
        al = al | ALARM_LOW_SPEED
    return al


def event_alarms(st: State) -> int:
    """The event alarms raised until acknowledged: end of track, position lost."""
    al = 0
    if (st.nev & NEV_END) != 0:
        al = al | ALARM_END_OF_TRACK
    if (st.nev & NEV_LOST) != 0:
        al = al | ALARM_POSITION_LOST
    return al
