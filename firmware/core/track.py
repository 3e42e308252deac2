"""NAV mode (issue 19): track control, the route as a chart plotter sends it, turned into a heading to steer.

The plotter's inputs (``Inputs.xte`` ... ``Inputs.arrival``, wire units of 129283 / 129284) are aged here like
the other inputs (``ages``). Per tick in MODE_NAV (``step``, before the planned law):

1. Position lost (the cross-track error or the navigation data older than ``cfg.nav_timeout``): back to
   heading mode (MODE_AUTO) holding the heading the reference steers, ALARM_POSITION_LOST until acknowledged.
2. Track keeping: integral line of sight. The lookahead ``D = nl0[p] + U nlt[p]`` (m and s per working point:
   ship lengths and a time at speed; the operator's lookahead replaces it when set), the heading to steer
   ``psi_d = track bearing - atan2(xte, D) + beta`` (the angle by CORDIC: 16 rounds of shifts and adds, no
   division), the correction capped at ``NAV_LOS_MAX``; ``beta`` the integral of the cross-track error
   against current and wind (``ni`` per point, tuned for a double pole at sqrt(U ki), damping 0.5),
   integrated only within ``|xte| < D / 8`` and clamped to ``cfg.nbmax`` (anti-windup). The heading to
   steer is handed to the planned law (``planned.set_heading``) when it moves by ``NAV_STEP`` or more (the
   reference rests between).
3. Turns, when the next leg's bearing is known (``wheel_over``, ``turn_step``): the arc of the preset radius R
   tangent to both legs. The ship ``y`` from the new leg's line on the turn's inside (the new leg through the
   waypoint, from bearing and distance) is ``eps = y - R (1 - cos a)`` short of the arc (a = the course
   change); the wheel-over point is ``eps <= lead sin a`` (``R tan(a/2) + lead`` before the waypoint on the
   old track), ``lead = U (nld + h)``: the ship's lag behind the reference (0.15 T per point) and half the
   time ``h`` the reference takes to build the rate U/R up at its a_max (``amax_nav``: at the speed;
   ``ramp_ticks``, at the set radius and the speed, a 32-bit division); the early course-change warning one
   minute before it (ALARM_COURSE_CHANGE), the wheel-over alarm from it (ALARM_WHEEL_OVER, while the turn
   lasts). The turn: the planned law turns to the next leg's bearing, in the turn's direction, at U/R until
   its rate has built up; from then on, with each fix, at ``U/R (1 - k atan(eps / D))`` (``st.nrt``, read by
   ``planned.turn_rate``): eps from the course still to turn (the heading less the old leg's crab angle,
   resolved at the angle turned), aimed ``nbk`` inside (the reference's braking at the end runs the ship that
   much farther), slower when short of the arc, faster when beyond, so that it comes onto the new leg's
   bearing on the new leg. It ends when the reference has arrived; until the plotter's track is the new leg
   (within ``NAV_LEG_TOL``) the line of sight steers the new leg from the waypoint's geometry, the integral
   held, aimed ``NAV_AFTER`` beyond it (a ship that ended a 90 deg turn inside the new leg would never cross
   the perpendicular a plotter sequences at). The crab in the turn includes the ship's drift angle on the arc,
   0.38 L / R (``NAV_SLIP``).
4. End of track (arrival circle entered or perpendicular passed, no next leg): MODE_AUTO on the track's
   bearing, ALARM_END_OF_TRACK until acknowledged.
5. Alarms while in NAV: cross-track error beyond the operator's limit, course difference (heading - track
   bearing beyond ``cfg.ncdl`` while not turning), low speed (below ``cfg.numin``).
"""

from __future__ import annotations

from .angle import diff_fine, fine_to_wire, heading_phase, norm_fine, sin_q14
from .fixed import abs32, add32, clamp, div_trunc, lshift32, mul_shift32, rshift_round, sub32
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
    RQ,
    XTE_LIMIT_MAX,
    XTE_LIMIT_MIN,
    Config,
    Inputs,
    State,
)
from .planned import set_heading, set_heading_dir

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
NAV_RAMP_MAX = 6000  # ticks: the reference's build-up (ramp_ticks) taken as at most this
NAV_BAND_SHIFT = 3  # the cross-track integral integrates within |xte| < lookahead / 2**NAV_BAND_SHIFT
# State.nev: the event alarms that stay raised until acknowledged (or NAV engaged again)
NEV_END = 1
NEV_LOST = 2
NTR_TRACK = 0  # State.ntr: keeping the track
NTR_TURN = 1  # turning onto the next leg
NAV_ARC_SHIFT = 23  # the arc's rate correction: U/R (1 - k atan(eps / D)), k = 2**(25.29 - this), about 4.9
NAV_ARC_COS = 14189  # Q14 cos 30 deg: within the turn's last 30 deg (the course still to turn) ...
NAV_ARC_LOW = 2  # ... k is 2**this times more (about 20; the loop's authority goes with sin of that course)
NAV_ARC_MIN_SHIFT = 2  # the turn's rate on the arc within U/R / 2**this .. U/R * 2**this
NTR_AFTER = 2  # the turn done, the plotter not yet on the new leg: the new leg from the waypoint's geometry
NAV_SLIP = 380  # the ship's drift angle on the arc: NAV_SLIP / 1000 L / R rad (L: nl0, the ship's length)
NAV_AQ_MAX = 1024  # the speed over the point's (Q8) taken as at most 4 in amax_nav (its square within int32)
NAV_BK = 537  # wheel_over: the turn's end aimed phi lead / 2 inside the arc (0.0082 / 2**26 in 2**-16)
NAV_AFTER = 1500  # cm: after a turn, until the plotter has sequenced, the new leg aimed this far beyond
NCA_Q = 8  # State.nrt outside a NAV turn, the current along the leg: 0.01 m/s Q8
NCA_SHIFT = 5  # the along-track current's filter: 2**-5 of each fix's difference (about 32 fixes)
NCA_DS_MAX = 8000  # cm: a fix's along-track progress taken as at most this (ds 256000 within int32)
NCA_MAX = 500 << NCA_Q  # the along-track current estimate within +-5 m/s
NCA_AGE_MAX = 255  # ticks: two fixes farther apart are not differenced (the interval times ts_ms in int32)


def atan2_fine(y: int, x: int) -> int:
    """atan(y / x) in fine units for NAV_DMIN <= x <= NAV_XMAX, |y| <= NAV_XMAX (CORDIC, vectoring mode, on
    x and y times 16 (below 2**28 * 1.65: no int32 overflow; |y| up to 2**25: 2**29 * 1.65); |error| < 5e-4
    rad)."""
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
    """cos of a wire angle (0..HEADING_FULL-1, or a difference of two: within a turn either way), Q14."""
    if a < 0:
        a = a + HEADING_FULL
    return sin_q14((heading_phase(a) + 16384) & 65535)


def _sin_q14_wire(a: int) -> int:
    """sin of a wire angle (0..HEADING_FULL-1, or a difference of two: within a turn either way), Q14."""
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


def _along_current(cfg: Config, inp: Inputs, st: State) -> None:
    """A fresh fix on the same leg as the previous one (st still holds it, at most cfg.nav_timeout old): the
    ground speed towards the destination (the distance to it, its decrease over the fixes' interval) less the
    water speed towards it (the log's speed resolved on the bearing to it: cos(heading - bwp)) is the current
    towards the destination, along the leg (bwp is the track's bearing within xte / dwp); low-passed into
    ``st.nrt`` (outside a NAV turn; 2**-NCA_SHIFT a fix; 0.01 m/s Q(NCA_Q), + = with the leg; a fix that
    would make it more than NCA_MAX is a jump, not taken). Not while a NAV turn runs or just ended (ntr !=
    NTR_TRACK: the ship's drift angle, the plotter's switch; nrt is the turn's rate then)."""
    if st.nav_age >= cfg.nav_timeout or st.nav_age >= NCA_AGE_MAX or st.ntr != NTR_TRACK or st.stw == 0:
        return
    if clamp(inp.btk, 0, HEADING_FULL - 1) != st.btk:
        return
    ds = clamp(sub32(st.dwp, clamp(inp.dwp, 0, NAV_XMAX)), -NCA_DS_MAX, NCA_DS_MAX)
    v = div_trunc(ds * (1000 << NCA_Q), (st.nav_age + 1) * cfg.ts_ms)  # ground speed towards it, Q(NCA_Q)
    u = mul_shift32(st.stw, _cos_q14_wire(st.heading - clamp(inp.bwp, 0, HEADING_FULL - 1)), 14 - NCA_Q)
    c = sub32(v, u)
    if abs32(c) > NCA_MAX:  # a jump of the position or the waypoint, not a current: not taken
        return
    st.nrt = add32(st.nrt, rshift_round(sub32(c, st.nrt), NCA_SHIFT))  # within +-NCA_MAX as c


def ages(cfg: Config, inp: Inputs, st: State) -> None:
    """The track inputs: latched when fresh (clamped to their ranges), aged otherwise; the along-track current
    from two fixes in a row (``_along_current``)."""
    if inp.xte_fresh != 0:
        st.xte = clamp(inp.xte, -NAV_XMAX, NAV_XMAX)
        st.xte_age = 0
    elif st.xte_age < AGE_MAX:
        st.xte_age = st.xte_age + 1
    if inp.nav_fresh != 0:
        _along_current(cfg, inp, st)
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
    if st.ntr == NTR_TURN:  # a turn left without leave_nav (STANDBY): nrt its rate, not the current
        st.nrt = 0
    st.ntr = NTR_TRACK
    st.nbeta = 0
    st.nev = 0
    return 1


def leave_nav(st: State) -> None:
    """NAV -> AUTO, holding what the reference steers now (from a turn: nrt, its rate there, is the current
    along the leg again, from the next fixes)."""
    st.mode = MODE_AUTO
    if st.ntr == NTR_TURN:
        st.nrt = 0
    st.ntr = NTR_TRACK


def _lookahead(cfg: Config, st: State) -> int:
    """The lookahead, cm: the operator's, or the working point's ship-length part plus speed times time."""
    if st.nla != 0:
        return st.nla * 100
    p = st.point
    return clamp(cfg.nl0[p] * 100 + st.stw * cfg.nlt[p], NAV_DMIN, NAV_XMAX)


def _speed_q(cfg: Config, st: State) -> int:
    """The speed over the active point's, Q8, at most NAV_AQ_MAX."""
    q = div_trunc(st.stw << 8, cfg.us[st.point] | 1)
    if q > NAV_AQ_MAX:
        q = NAV_AQ_MAX
    return q


def amax_nav(cfg: Config, st: State) -> int:
    """The reference's a_max at the measured speed: the active point's times (U / U_p)**2 (the rudder's yaw
    moment goes with U**2: the design's a_max per U**2 is 141, 139, 137, 134 at the four points), at most the
    point's cap ``cfg.ac`` (as planned._reference; >= 0). The active point's a_max alone (before change N at
    navturns) is the one at the point's speed: at 7 m/s on the point of 8.4 m/s 1.44 times the reference's,
    the build-up h 19 s against 28 s, the wheel-over point 60 m late on the old track and the ship 30-45 m
    beyond the arc when its rate had built up."""
    p = st.point
    q = _speed_q(cfg, st)
    a = mul_shift32(mul_shift32(st.rudder_limit, cfg.am_m[p], cfg.am_s[p]), q * q, 16)
    if a > cfg.ac[p]:
        a = cfg.ac[p]
    return a


def rmax_nav(cfg: Config, st: State) -> int:
    """The reference's rate at the rudder limit at the measured speed: the active point's r_max times U / U_p
    (the steady rate at a rudder goes with U: 12,100-13,600 per m/s at the four points; >= 0). A radius the
    rudder cannot make: the reference builds its rate up to this, not to U/R (the lead and the turn's end
    from U/R put the wheel-over point of a 300 m radius at 7 m/s 1.6 km before the waypoint)."""
    p = st.point
    return mul_shift32(mul_shift32(st.rudder_limit, cfg.rm_m[p], cfg.rm_s[p]), _speed_q(cfg, st), 8)


def ramp_ticks(r: int, amax: int) -> int:
    """Half the time the reference takes to build the rate ``r`` up (or brake it down) at ``amax``, ticks
    (at most NAV_RAMP_MAX): its turn lags an arc begun at once by that much (the rate ramps linearly)."""
    return clamp(div_trunc(abs32(r), lshift32(amax, 1) | 1), 0, NAV_RAMP_MAX)  # | 1: never 0


def wheel_over(cfg: Config, st: State) -> int:
    """2 when the ship is at the wheel-over point of the turn onto the next leg, 1 within NAV_WARN_S of it.

    On the arc of the set radius R tangent to both legs, with the whole course change ``a`` still to turn,
    the distance to the new leg's line is ``R (1 - cos a)``; the ship, ``y`` from that line on the turn's
    inside (the new leg through the waypoint, from the waypoint's bearing and distance), is ``eps = y - R (1
    - cos a)`` short of the arc's start along ``sin a`` of its track: the wheel-over point is where ``eps <=
    lead sin a``, ``lead = U (nld + h)`` (the ship's lag behind the reference and half the reference's
    build-up of the rate U/R at a_max: ramp_ticks), and the warning ``eps <= (lead + U NAV_WARN_S) sin a``.
    On the old track that is ``R tan(a/2) + lead`` before the waypoint (a at most NAV_TURN_MAX); off it the
    arc through the ship's position. Products of int32 within int64, no division.

    At the wheel-over point it also plans the turn's end (``st.nbk``, m): the reference brakes the rate r
    (U/R) to 0 in 2h and the ship follows it nld late, so over its last ``phi = r h`` of heading it runs
    ``U phi (h / 6 + nld)`` farther towards the new leg than the arc would; ``phi lead / 2`` is that within
    a few per cent at the working points (h about nld), and the arc is aimed that much inside."""
    d = _diff_wire(st.bnx, st.btk)
    a = abs32(d)
    y = leg_xte(st, st.bnx)
    if a > NAV_TURN_MAX:
        a = NAV_TURN_MAX
    s = _sin_q14_wire(a)
    if d < 0:
        y = -y
    eps = sub32(y, mul_shift32(st.radius * (16384 - _cos_q14_wire(a)), 100, 14))
    rs = mul_shift32(st.stw, st.rad_k, RAD_SHIFT)
    r = rmax_nav(cfg, st)  # the rate the reference builds up: U/R, or less where the rudder cannot make it
    if r < rs:
        rs = r
    ramp = ramp_ticks(rs, amax_nav(cfg, st))
    lead = st.stw * cfg.nld[st.point] + ((st.stw * ramp) >> 10) * ((cfg.ts_ms * 1049) >> 10)  # cm
    if eps <= mul_shift32(lead, s, 14):
        # phi lead / 2 in m, phi = rs ramp in fine (1 rad = 2**25.29 fine): lead phi 0.0082 / 2**26
        st.nbk = min(mul_shift32(lead, mul_shift32(rs, ramp * NAV_BK, RQ + 16), 26), 255)  # >= 0
        return 2
    if eps <= mul_shift32(lead + st.stw * NAV_WARN_S, s, 14):
        return 1
    return 0


def leg_xte(st: State, b: int) -> int:
    """The cross-track error (cm, + right) from the leg of bearing ``b`` through the waypoint."""
    return mul_shift32(st.dwp, _sin_q14_wire(b - st.bwp), 14)  # sin of a difference within a turn


def new_leg_xte(st: State) -> int:
    """The cross-track error from the turn's new leg (cm, + right of it): the plotter's once it has sequenced
    to the new leg (its track within NAV_LEG_TOL of it), before that from the waypoint's bearing and
    distance (the new leg through the waypoint)."""
    if abs32(_diff_wire(st.btk, st.ntk)) < NAV_LEG_TOL:
        return st.xte
    return leg_xte(st, st.ntk)


def along_ratio(cfg: Config, st: State) -> int:
    """The along-track current (``st.nrt`` outside a NAV turn) over the speed through the water (0.0001 rad:
    the crab angle it makes when the leg turns by 90 deg), within +-nbmax."""
    lim = cfg.nbmax >> FINE_SHIFT
    c = clamp(st.nrt, -NCA_MAX, NCA_MAX)  # (as _along_current keeps it; the product within int32)
    return clamp(div_trunc(c * 625, (st.stw | 1) * 16), -lim, lim)  # 10**4 / 2**NCA_Q = 625 / 16


def _crab_onto_new(cfg: Config, st: State, d: int) -> int:
    """The crab angle (fine, within +-nbmax) the new leg needs, ``d`` (wire) from the old one: the old leg's
    crab across it (nbo) at cos d, the current along it over U (nbeta in a turn) at sin d (the cross current
    on the new leg: c_x cos d - c_a sin d)."""
    return clamp(add32(mul_shift32(st.nbo << (FINE_SHIFT + 4), _cos_q14_wire(d), 14),
                       mul_shift32(st.nbeta, _sin_q14_wire(d), 14)), -cfg.nbmax, cfg.nbmax)


def turn_step(cfg: Config, st: State) -> None:
    """The NAV turn's rate (``st.nrt``, read by ``planned.turn_rate``): the ship kept on the arc of the set
    radius tangent to both legs. On that arc, with ``rho`` the course still to turn, the distance still to
    go to the new leg is ``R (1 - cos rho)``; ``eps = y - R (1 - cos rho) - nbk`` (y: the new leg's
    cross-track error on the turn's inside; rho: from the heading less the old leg's crab angle, resolved
    at the angle turned) is the error from the arc, positive when the ship is short of it. Once the
    reference has built its rate up (at U/R: the wheel-over lead is for that) the rate is
    ``U/R (1 - k atan(eps / D))``, k = 2**25.29 / 2**NAV_ARC_SHIFT (about 20), between U/R / 4 and 4 U/R (the
    reference caps it at the rudder limit's rate): slower when short, faster when beyond, so that the ship
    comes onto the new leg's bearing on the new leg (``eps' = -k U sin(rho) eps / D``). It runs with each
    fix the plotter sends (``nav_age == 0``)."""
    rs = mul_shift32(st.stw, st.rad_k, RAD_SHIFT)
    if st.nrt == 0:
        # the reference is still building up its rate (the wheel-over lead is for that): at U/R until it has;
        # then the arc is kept from the next fix
        if abs32(st.rr) >= rs - (rs >> 4):
            st.nrt = rs
        return
    y = new_leg_xte(st)
    # the ship's course over ground: its heading less its crab angle. The old leg's current resolved at the
    # angle turned so far phi: across it (the integral's crab nbo) at cos phi, along it (nbeta in the turn:
    # the current along the old leg over U) at sin phi
    # (cos / sin of a difference within a turn either way: _cos_q14_wire / _sin_q14_wire take it as it is);
    # and the ship's drift angle on the arc: its course lags the heading by NAV_SLIP / 1000 L / R (the steady
    # turn's beta = 0.38 r L / U at r = U / R: measured 9-10 s times r at 6.6 m/s). A constant of the turn,
    # not the reference's rate: the drift taken from the rate fed back (a slower rate, less drift, the
    # course looked farther on, the arc's rate slower still: a loop gain k U 0.38 L sin(rho) / (D U) of 2.6
    # at this coefficient, 1 at the old 0.3 nld r, which made the arc's rate swing between U/4R and 4U/R)
    dr = div_trunc(cfg.nl0[st.point] * NAV_SLIP * 10, st.radius | 1)  # 0.0001 rad
    if st.rem < 0:  # a turn to port (the reference's angle still to turn keeps the turn's sign)
        y = -y
        dr = -dr
    phi = st.heading - st.nob
    crab = add32(_crab_onto_new(cfg, st, phi) >> FINE_SHIFT, dr)  # (within nbmax, as on the new leg)
    c = _cos_q14_wire(st.ntk - st.heading + crab)  # of the course still to turn
    yd = add32(mul_shift32(st.radius * (16384 - c), 100, 14), st.nbk * 100)
    eps = sub32(y, yd)  # |y| <= 2**24, 0 <= yd < 2**23: within atan2_fine's int32 rounds
    corr = atan2_fine(eps, _lookahead(cfg, st))
    if c > NAV_ARC_COS:  # the turn's last 30 deg: the gain 2**NAV_ARC_LOW times (|corr| < 2**27 before)
        corr = corr * (1 << NAV_ARC_LOW)
    # between U/R / 4 and 4 U/R (the reference caps it at the rudder limit's rate at the present speed)
    st.nrt = clamp(sub32(rs, mul_shift32(rs, corr, NAV_ARC_SHIFT)), rs >> NAV_ARC_MIN_SHIFT,
                   lshift32(rs, NAV_ARC_MIN_SHIFT))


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
            st.nbeta = _crab_onto_new(cfg, st, st.ntk - st.nob)  # the integral on the new leg
            st.nrt = 0  # the current along the new leg: from its first fixes (_along_current)
        elif st.nav_age == 0:
            turn_step(cfg, st)  # the arc's rate: with each fix the plotter sends (its cost once a second)
    elif st.ntr == NTR_TRACK and st.nxv != 0 and abs32(_diff_wire(st.bnx, st.btk)) >= NAV_TURN_MIN:
        w = wheel_over(cfg, st)
        if w == 2:
            d = _diff_wire(st.bnx, st.btk)
            st.ntr = NTR_TURN
            st.ntk = st.bnx
            # the integral onto the new leg: the current seen on the old leg, across it (the integral's crab)
            # and along it (nrt / U), projected on the new one; during the turn nbeta holds the along part
            st.nbo = clamp(st.nbeta >> (FINE_SHIFT + 4), -127, 127)  # its crab angle, 16 wire (11.6 deg)
            st.nob = st.btk
            st.nbeta = lshift32(along_ratio(cfg, st), FINE_SHIFT)
            h = fine_to_wire(norm_fine(add32(st.bnx << FINE_SHIFT, _crab_onto_new(cfg, st, d))))
            # the turn onto the new leg's bearing plus the crab it needs there
            set_heading_dir(st, h, 1 if d < 0 else 0)
            st.nrt = 0  # U/R while the rate builds up (planned.turn_rate)
            al = al | ALARM_WHEEL_OVER
        elif w == 1:
            al = al | ALARM_COURSE_CHANGE
    if st.ntr != NTR_TURN:
        bt = st.btk
        e = st.xte
        dl = _lookahead(cfg, st)
        if st.ntr == NTR_AFTER:
            # after the turn: the new leg (through its waypoint, from bearing and distance, until the plotter
            # has sequenced: one advancing at the perpendicular does not after a turn of 90 deg or more that
            # ended on the new leg), the integral held until it has
            bt = st.ntk
            e = new_leg_xte(st)
            if abs32(_diff_wire(st.btk, st.ntk)) < NAV_LEG_TOL:
                st.ntr = NTR_TRACK
            elif _diff_wire(st.ntk, st.nob) > 0:
                # not sequenced yet: the new leg aimed NAV_AFTER beyond (to the turn's outside), so that a
                # ship that ended a turn of 90 deg inside the new leg crosses the plotter's perpendicular
                e = e + NAV_AFTER
            else:
                e = e - NAV_AFTER
        corr = clamp(atan2_fine(e, dl), -NAV_LOS_MAX, NAV_LOS_MAX)
        if heading_ok != 0 and st.ntr == NTR_TRACK and abs32(e) < (dl >> NAV_BAND_SHIFT):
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
