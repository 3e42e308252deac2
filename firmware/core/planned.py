"""The planned law (``Config.law = LAW_PLANNED``, the default): the turn planned as a reference, followed.

Per tick, in AUTO/TURN:

1. Reference model (heading ``pr``, rate ``rr``, acceleration = the change of ``rr``): ``rem`` is the signed
   angle still to turn (relative changes add to it, so a sum beyond 180 deg still turns the way it was
   ordered; an absolute heading goes the short way unless the command names a direction). The rate is
   limited to ``r_max = min(preset rate, c K limit)``: the preset rate is the preset rate of turn, or U/R in
   radius mode (U the speed through water, R the preset radius); the steady rate the rudder limit gives at
   the active working point, times c < 1, still caps it. Its change is limited to ``a_max`` (from K, T
   and the rudder limit), and the rate is braked so that it arrives without overshoot:
   ``|rr| <= sqrt(2 a_max |rem|)``.
2. Feedforward through the active point's Nomoto model: ``d_ff = (T dr/dt + r) / K``.
3. Feedback on the reference's error ``pr - heading`` (with the yaw deadband of the weather setting) and
   damping on ``rr - r_measured`` (the gyro's rate of turn; a filtered heading derivative when it is not
   fresh), through a first-order wave filter; the integrator is the weather helm, held while the reference
   turns, seeded at engage from the present rudder.
   With the automatic weather setting, a seaway (detected from the yaw activity) blends in the sea law: a
   feedback of lower bandwidth behind a second wave filter stage, and the weather helm from the helm
   observer (a disturbance observer on the point's Nomoto model), so that wave yaw does not reach the rudder.
4. The order: clamped to the rudder limit, moved at most at the gear's rate, and only when the law asks for
   at least ``order_db`` more than the present order (no per-tick dither).

Heading lost or frozen: the reference stops where the ship was last seen (the rest is added to ``rem``) and
the rudder goes midships at the gear's rate; at recovery the reference restarts from the measured heading and
rate of turn.
"""

from __future__ import annotations

from .angle import diff_fine, heading_phase, norm_fine, sin_q14
from .fixed import (
    abs32,
    add32,
    add64,
    clamp,
    div_trunc,
    isqrt64,
    lshift32,
    lshift64,
    mul64,
    mul_shift32,
    mul_shift64,
    rshift_round,
    sat16,
    sat32,
    sat64,
    sub32,
)
from .io import (
    FINE_SHIFT,
    FULL_FINE,
    HEADING_FULL,
    ISHIFT,
    MAX_POINTS,
    MODE_NAV,
    MODE_TURN,
    RAD_SHIFT,
    REM_MAX,
    RQ,
    SPEED_W_SHIFT,
    TURN_RADIUS,
    WEATHER_AUTO,
    WEATHER_STEP,
    Config,
    State,
)

WDB_SHIFT = 10  # automatic weather: the yaw activity averaged over about 2**10 ticks
VF_Q = 8  # the filtered speed through water (st.vf): 0.01 m/s in Q8
CRUISE_SHIFT = 4  # cruising near r_max: the reference rate closes 1/2**4 of its gap per tick
NOTCH_SHIFT = 30  # the sea law's wave filter: its coefficients Config.nf, nq, ng in Q30 (core change 14)
PULL_SHIFT = 15  # the sea law: the weather helm follows the helm observer's within 2**(PULL_SHIFT - 8) ticks
# the reference waiting for a ship at its rudder limit comes down to the ship's rate at 2**HOLD_SHIFT a_max
# (at a_max it trailed a ship slowing in a seaway, 10 deg behind: issue 12, the crossing's leg 2)
HOLD_SHIFT = 2
NTR_TURN = 1  # track.NTR_TURN, State.ntr in a NAV turn onto the next leg (track imports this module)
# the brake planned at the speed the ship will have when it brakes (a falling speed: _brake_accel)
TREND_DB = 8 << VF_Q  # the speed trend vf2 - vf (0.01 m/s Q(VF_Q)) below which the speed counts as steady
TREND_MAX = 1 << 16  # the trend used at most (2.56 m/s lag)
BRAKE_TICKS_MAX = 1 << 14  # the braking time looked ahead at most (ticks)


def change_heading(st: State, arg: int) -> None:
    """A relative change (0.0001 rad, signed): added to the angle still to turn, in its own direction."""
    rem = st.rem
    hi = (REM_MAX - rem) >> FINE_SHIFT
    lo = -((REM_MAX + rem) >> FINE_SHIFT)
    a = clamp(arg, lo, hi)
    st.rem = add32(rem, a << FINE_SHIFT)
    h = st.hts + a
    if h >= HEADING_FULL:
        h = h - HEADING_FULL
    if h < 0:
        h = h + HEADING_FULL
    st.hts = h


def set_heading(st: State, hts: int) -> None:
    """An absolute heading to steer: the short way from the reference; exactly 180 deg turns to starboard."""
    st.hts = hts
    st.rem = diff_fine(hts << FINE_SHIFT, st.pr)


def set_heading_dir(st: State, hts: int, port: int) -> None:
    """An absolute heading to steer reached turning the named way (127237's / HTC's commanded rudder
    direction): ``port`` = 0 to starboard, 1 to port; from the reference, the long way if need be (less than
    one full turn; the heading of the reference itself: no turn)."""
    st.hts = hts
    d = diff_fine(hts << FINE_SHIFT, st.pr)
    if port == 0 and d < 0:
        d = d + FULL_FINE
    if port != 0 and d > 0:
        d = d - FULL_FINE
    st.rem = d


def turn_rate(st: State) -> int:
    """The preset rate of the planned turn, Q(RQ) fine per tick: the preset rate of turn, or in radius mode
    the speed through water over the preset radius (the last speed while the log is lost; 0 at rest)."""
    if st.mode == MODE_NAV and st.ntr != 0:
        # NAV turns: on the radius; once the rate has built up, the rate that keeps it on the arc (track.py)
        if st.ntr == 1 and st.nrt != 0:
            return st.nrt
        return mul_shift32(st.stw, st.rad_k, RAD_SHIFT)
    if st.turn_mode == TURN_RADIUS:
        return mul_shift32(st.stw, st.rad_k, RAD_SHIFT)
    return lshift32(st.rot_step, RQ)


def engage(cfg: Config, st: State) -> None:
    """The reference starts at the ship's heading, at rest; the integrator is seeded by the caller. The
    automatic weather's yaw activity starts below its threshold: the calm law steers the first minutes."""
    st.pr = st.heading << FINE_SHIFT
    st.rr = 0
    st.rem = 0
    st.fb = 0
    st.rd = 0
    st.hr = 0
    st.wdb = cfg.swh
    st.sr = 0
    st.sr2 = 0
    st.se = 0
    st.fb2 = 0
    st.fb3 = 0
    st.qr1 = 0
    st.qr2 = 0
    st.qu1 = st.u
    st.qu2 = st.u
    st.vf = st.stw << VF_Q
    st.vf2 = st.vf
    helm_seed(st)


HELM_Q = 14  # the weather helm's cos/sin, Q14 (angle.sin_q14)


def helm_at(st: State, c: int, s: int) -> int:
    """The weather helm at the heading whose cos, sin (Q14) are ``c``, ``s``: wn cos + we sin."""
    return add64(mul_shift64(st.wn, c, HELM_Q), mul_shift64(st.we, s, HELM_Q))


def helm_add(st: State, c: int, s: int, inc: int, ilim: int) -> None:
    """Integrate ``inc`` (the helm's change wanted at this heading) into the north and east components.

    Every operand is within the rudder limit (``ilim`` < 2**42) and cos, sin within 2**14: no product or sum
    saturates (the C port multiplies plainly)."""
    inc = clamp(inc, -ilim, ilim)
    st.wn = clamp(add64(st.wn, mul_shift64(inc, c, HELM_Q)), -ilim, ilim)
    st.we = clamp(add64(st.we, mul_shift64(inc, s, HELM_Q)), -ilim, ilim)


def helm_seed(st: State) -> None:
    """The earth-frame weather helm from ``st.integ`` at the present heading (engage)."""
    ph = heading_phase(st.heading)
    st.wn = mul_shift64(st.integ, sin_q14((ph + 16384) & 65535), HELM_Q)
    st.we = mul_shift64(st.integ, sin_q14(ph), HELM_Q)


def heading_rate(st: State, moved_fine: int, fresh: int) -> None:
    """The rate of turn from the heading (fallback): a first-order filter of the per-tick change."""
    if fresh != 0:
        st.hr = add32(st.hr, rshift_round(sub32(lshift32(moved_fine, RQ), st.hr), 3))


def measured_rate(cfg: Config, st: State) -> int:
    """The ship's rate of turn in reference units: the gyro's when fresh, else the heading's derivative."""
    if st.rot_age <= cfg.heading_timeout:
        return mul_shift32(st.rot, cfg.rq_m, cfg.rq_s)
    return st.hr


def speed_filter(cfg: Config, st: State) -> None:
    """The speed through water low-passed over tau_v (``cfg.vf``) for the reference's limits; with the
    speed log lost it follows the last value (speed_segment then takes the active point)."""
    u = st.stw << VF_Q
    if st.stw_age > cfg.stw_timeout:
        st.vf = u
        st.vf2 = u
    else:
        st.vf = add32(st.vf, mul_shift32(sub32(u, st.vf), cfg.vf_m, cfg.vf_s))
        st.vf2 = add32(st.vf2, mul_shift32(sub32(st.vf, st.vf2), cfg.vf_m, cfg.vf_s))


def speed_segment(cfg: Config, st: State) -> int:
    """Where the measured speed lies between the working points: ``lo << 16 | w``.

    The reference's limits (r_max, a_max) are interpolated between point ``lo`` and ``lo + 1`` with the
    weight ``w`` (Q12, 0..4096) so that they follow the ship's speed, not the controller switch (a speed
    order mid-turn: the reference slows with the ship, not 3 min later when the hysteresis and the dwell let
    the controller switch). The feedforward stays the active point's (interpolating it too put the paper
    plant's calm turns at 0.53 deg and made the order chatter at the rudder limit at 0.65 U_nom). Below the
    first point's speed: the first point; above the last: the last; speed log lost: the active point.
    The speed is the low-passed one (``st.vf``, speed_filter): at the log's 1 Hz noise (0.02 m/s) r_max
    jumped by several a_max per sample, the reference rate chased it at a_max and the acceleration
    feedforward (30 % of the rudder limit) made the order chatter at the limit (issue 12, law-turns-065).
    """
    return segment_at(cfg, st, st.vf)


def segment_at(cfg: Config, st: State, vf: int) -> int:
    """speed_segment at the speed ``vf`` (0.01 m/s Q(VF_Q), >= 0)."""
    n = cfg.n_points
    if st.stw_age > cfg.stw_timeout or n < 2:
        return st.point << 16
    u = vf >> VF_Q
    if u < cfg.us[0]:
        return 0
    lo = 0
    k = 0
    while k < MAX_POINTS and lo < n - 2 and u >= cfg.us[lo + 1]:
        lo = lo + 1
        k = k + 1
    if u >= cfg.us[lo + 1]:
        return (lo + 1) << 16
    w = mul_shift32(vf - (cfg.us[lo] << VF_Q), cfg.ui_m[lo], cfg.ui_s[lo] + VF_Q)
    w = clamp(w, 0, 1 << SPEED_W_SHIFT)
    return (lo << 16) | w


def at_speed(x: int, m: tuple[int, ...], s: tuple[int, ...], seg: int) -> int:
    """``x`` times the per-point coefficient ``m/2**s`` interpolated at the speed segment ``seg``."""
    lo = seg >> 16
    w = seg & 0xFFFF
    y = mul_shift32(x, m[lo], s[lo])
    if w == 0:
        return y
    return add32(y, mul_shift32(sub32(mul_shift32(x, m[lo + 1], s[lo + 1]), y), w, SPEED_W_SHIFT))


def _brake_accel(cfg: Config, st: State, amax: int, d: int, rmax: int) -> int:
    """The acceleration the brake is planned with: a_max at the speed the ship will have when it has braked.

    While the speed falls (the trend ``vf2 - vf`` beyond TREND_DB; vf lags the speed by about the trend,
    vf2 by twice it), the speed at the end of a brake at a_max from the present rate, ``|rr| / a_max``
    ticks ahead, is extrapolated from the trend; a_max there (<= a_max now, >= the slowest working point's)
    plans the brake. Steady or rising speed: a_max. Computed only when the brake may bind (the braking
    curve at the slowest point's acceleration below r_max for the ``d`` still to turn).

    Issue 12, the crossing's start: the -30.4 deg change ordered as the ship slows from 7 to 2.8 m/s.
    Braked at the a_max of the speed at the start of the brake, the reference's braking curve shrank with
    the speed faster than a_max let the rate fall; the reference arrived at 0.12 deg/s, stopped in one tick,
    and the ship, its rudder on the stop, went 1.8 deg past.
    """
    t = sub32(sub32(st.vf2, st.vf), TREND_DB)
    if t <= 0:
        return amax
    lo = clamp(mul_shift32(st.rudder_limit, cfg.am_m[0], cfg.am_s[0]), 1, amax)
    if lshift64(d * lo, RQ + 1) >= rmax * rmax:
        return amax  # cruising at r_max whatever the brake's acceleration
    t = clamp(t, 0, TREND_MAX)
    tb = clamp(div_trunc(abs32(st.rr), amax), 0, BRAKE_TICKS_MAX)
    ub = sub32(sub32(st.vf, t), mul_shift32(t * tb, cfg.vf_m, cfg.vf_s))  # t tb <= 2**30
    if ub < 0:
        ub = 0
    ab = at_speed(st.rudder_limit, cfg.am_m, cfg.am_s, segment_at(cfg, st, ub))
    return clamp(ab, lo, amax)


def _reference(cfg: Config, st: State, seg: int, hold: int, rm: int) -> int:
    """One step of the reference model; returns its acceleration (Q(RQ) fine per tick^2).

    ``hold`` = 1: the rudder is at its limit in the turning direction: the reference rate may not grow, and
    it comes down to the ship's measured rate ``rm`` at 2**HOLD_SHIFT a_max (the reference waits for a ship
    that cannot follow), with no acceleration returned (no feedforward of the wait: it pushed the order off
    the stop, the reference ran on and the wait was lost). Issue 12, the crossing's leg 2 (-97.2 deg at the
    Gulf of La Spezia's mouth, the ship slowing from 5.2 to 2.4 m/s with the wind on the bow in sea state 4):
    coming down at a_max the rate trailed the ship's falling one, the ship fell 10.7 deg behind the reference
    with the rudder on its stop and raised the off-heading alarm; now 4.4-5 deg (law-cross-mouth).
    """
    lim = st.rudder_limit
    rmax = at_speed(lim, cfg.rm_m, cfg.rm_s, seg)
    rs = turn_rate(st)
    if rs < rmax:
        rmax = rs
    if rmax < 1:
        rmax = 1
    amax = at_speed(lim, cfg.am_m, cfg.am_s, seg)
    if amax > cfg.ac[st.point]:
        amax = cfg.ac[st.point]  # the gear reaches the braking rudder in time (design accel_cap)
    if amax < 1:
        amax = 1
    rem = st.rem
    d = abs32(rem)
    # braking: |rr| <= sqrt(2 a_max |rem|) (rr, a_max in Q(RQ): rr^2 = 2 a_max d 2**RQ)
    v = rmax
    x = 0
    if d != 0:  # holding a course (rem = 0) brakes to rest whatever the acceleration
        x = lshift64(d * _brake_accel(cfg, st, amax, d, rmax), RQ + 1)
    cruise = 1
    if x < rmax * rmax:
        v = isqrt64(x)
        cruise = 0
    if rem < 0:
        v = -v
    if hold != 0 and ((rem > 0 and rm < v) or (rem < 0 and rm > v)):
        v = rm
        cruise = 0
    rr = st.rr
    gap = sub32(v, rr)
    dv = rshift_round(gap, CRUISE_SHIFT)
    if cruise != 0 and abs32(dv) <= amax and ((v > 0 and rr > 0) or (v < 0 and rr < 0)):
        # cruising near r_max (which drifts with the filtered speed): close the gap smoothly, not in a_max
        # steps each time r_max moves (each step put the acceleration feedforward on the order for one tick);
        # the last few units at once (the rate reaches r_max, as the float twin's does)
        if dv == 0:
            dv = gap
    else:
        s = 0
        if hold != 0:
            s = HOLD_SHIFT  # waiting: down to the ship's rate 2**HOLD_SHIFT times faster
        dv = clamp(gap >> s, -amax, amax) * (1 << s)
    if hold != 0 and ((dv > 0 and rr >= 0) or (dv < 0 and rr <= 0)):
        dv = 0
    nr = add32(rr, dv)
    stepf = rshift_round(nr, RQ)
    if (rem > 0 and stepf >= rem) or (rem < 0 and stepf <= rem) or (rem == 0 and abs32(nr) <= amax):
        st.pr = norm_fine(st.pr + rem)  # arrived
        st.rem = 0
        nr = 0
    else:
        st.pr = norm_fine(st.pr + stepf)
        st.rem = sub32(rem, stepf)
    st.rr = nr
    if hold != 0:
        rr = nr  # waiting: no acceleration feedforward (the rudder is on its stop)
    return sub32(nr, rr)


def _deadband(cfg: Config, st: State, e: int, turning: int) -> int:
    """The weather setting's yaw deadband on the error (fine): a manual level (off and automatic: none)."""
    w = cfg.weather
    if w == 0 or w >= WEATHER_AUTO:
        return e  # automatic: the sea law instead of a deadband (_sea_weight)
    db = (w * WEATHER_STEP) << FINE_SHIFT
    return sub32(e, clamp(e, -db, db))


def _sea_weight(cfg: Config, st: State, rm: int, turning: int, e: int) -> int:
    """Automatic weather: the sea weight 0 (the calm law) .. 256 (the sea law).

    The sea state is not known to the firmware: the yaw activity is the mean |rate error| (r_r - r,
    band-passed between tau_s, against the gyro's noise, and tau_sw, against the slow transients after a turn
    or a speed change) while holding a course, over about 2**WDB_SHIFT ticks (computed only with the
    automatic setting); the weight grows from activity sa0 to sa0 + 256/sag. Off course (the heading error
    low-passed over tau_sw beyond se1) it gives way to the calm law again, fully at se2 (engaging in a
    seaway, a ship that cannot follow).
    """
    st.sr = add32(st.sr, mul_shift32(sub32(sub32(st.rr, rm), st.sr), cfg.sf_m, cfg.sf_s))
    st.sr2 = add32(st.sr2, mul_shift32(sub32(st.sr, st.sr2), cfg.sw_m, cfg.sw_s))
    if turning == 0:
        if st.mode == MODE_TURN or (st.mode == MODE_NAV and st.ntr == NTR_TURN):
            # the turn has just ended (a NAV turn onto the next leg too, whose mode stays NAV): the calm law
            # brings it home (the sea law held off again)
            st.wdb = cfg.swh
        st.wdb = add32(st.wdb, rshift_round(sub32(abs32(sub32(st.sr, st.sr2)), st.wdb), WDB_SHIFT))
    st.se = add32(st.se, mul_shift32(sub32(e, st.se), cfg.sw_m, cfg.sw_s))
    w = clamp(mul_shift32(sub32(st.wdb, cfg.sa0), cfg.sag_m, cfg.sag_s), 0, 256)
    k = clamp(mul_shift32(sub32(cfg.se2, abs32(st.se)), cfg.seg_m, cfg.seg_s), 0, 256)
    return rshift_round(w * k, 8)


def _helm(cfg: Config, st: State, p: int, rm: int) -> int:
    """The helm observer (fine rudder): the rudder beyond what the point's Nomoto model needs for the
    measured rate, u - (T dr/dt + r)/K, through two first-order filters of tau_q (a disturbance observer:
    its steady state is the weather helm; the wave yaw above 1/tau_q does not reach it). With Q the two
    filters, Q (T s + 1) r = r2 + (T / tau_q) (r1 - r2): no derivative of the noisy rate is taken."""
    a_m = cfg.qf_m
    a_s = cfg.qf_s
    st.qr1 = add32(st.qr1, mul_shift32(sub32(rm, st.qr1), a_m, a_s))
    st.qr2 = add32(st.qr2, mul_shift32(sub32(st.qr1, st.qr2), a_m, a_s))
    st.qu1 = add32(st.qu1, mul_shift32(sub32(st.u, st.qu1), a_m, a_s))
    st.qu2 = add32(st.qu2, mul_shift32(sub32(st.qu1, st.qu2), a_m, a_s))
    r = add32(st.qr2, mul_shift32(sub32(st.qr1, st.qr2), cfg.qt_m[p], cfg.qt_s[p]))
    return sub32(st.qu2, mul_shift32(r, cfg.fr_m[p], cfg.fr_s[p]))


def _wave_filter(cfg: Config, st: State) -> int:
    """The sea law's wave filter on the feedback ``st.fb`` (fine rudder; core change 14): a 2nd-order
    low-pass at w_p (damping q / 2) with a notch zero at w_z in the wave band, unity at DC,
    y = LP + (w_p / w_z)^2 HP of a state variable filter (Chamberlin: ``fb2`` its low-pass, ``fb3`` its
    band-pass; f = w_p Ts). The wave-frequency yaw (encounter 0.3-1.5 rad/s) does not reach the rudder: at
    w_z nothing, above it (w_p / w_z)^2."""
    lp = add32(st.fb2, mul_shift32(st.fb3, cfg.nf, NOTCH_SHIFT))
    hp = sub32(sub32(st.fb, lp), mul_shift32(st.fb3, cfg.nq, NOTCH_SHIFT))
    st.fb3 = add32(st.fb3, mul_shift32(hp, cfg.nf, NOTCH_SHIFT))
    st.fb2 = lp
    return add32(lp, mul_shift32(hp, cfg.ng, NOTCH_SHIFT))


def planned_step(cfg: Config, st: State, heading_ok: int) -> int:
    """One tick of the planned law in AUTO/TURN; sets ``st.u`` and ``st.order``.

    Returns 1 when the law asked for more than the rudder limit (the order was clamped).
    """
    p = st.point
    lim = st.rudder_limit << FINE_SHIFT
    hf = st.heading << FINE_SHIFT
    target = 0
    exceeded = 0
    if heading_ok == 0 or st.frozen != 0:
        # the reference stops with the ship (last seen heading); the rest of the turn stays to do
        st.rem = clamp(add32(st.rem, diff_fine(st.pr, hf)), -REM_MAX, REM_MAX)
        st.pr = hf
        st.rr = 0
    rm = measured_rate(cfg, st)
    if heading_ok == 0:
        st.frozen = 1
        st.fb = 0
        st.rd = 0
    else:
        if st.frozen != 0:
            # recovery: the reference restarts from the measured heading and rate of turn
            rs = turn_rate(st)
            st.rr = clamp(rm, -rs, rs)
            st.frozen = 0
        hold = 0
        if (st.u >= lim and st.rr > 0) or (st.u <= -lim and st.rr < 0):
            hold = 1
        speed_filter(cfg, st)
        seg = speed_segment(cfg, st)
        acc = _reference(cfg, st, seg, hold, rm)
        turning = 0
        if st.rem != 0 or st.rr != 0:
            turning = 1
        e = _deadband(cfg, st, diff_fine(st.pr, hf), turning)
        w = 0
        helm = 0
        if cfg.weather >= WEATHER_AUTO:  # the detector and the helm observer run with the automatic setting
            w = _sea_weight(cfg, st, rm, turning, e)
            helm = _helm(cfg, st, p, rm)
        ff = add32(mul_shift32(st.rr, cfg.fr_m[p], cfg.fr_s[p]), mul_shift32(acc, cfg.fa_m[p], cfg.fa_s[p]))
        # the damping's rate error r_r - r low-passed over tau_d (the gyro's noise; both rates lag alike, so a
        # ship that follows the reference gets no damping from the filter's lag)
        st.rd = add32(st.rd, mul_shift32(sub32(sub32(st.rr, rm), st.rd), cfg.rd_m, cfg.rd_s))
        raw = add32(mul_shift32(e, cfg.gp_m[p], cfg.gp_s[p]), mul_shift32(st.rd, cfg.gd_m[p], cfg.gd_s[p]))
        if w > 0:
            # the sea law's feedback (lower bandwidth), blended in by the sea weight
            raws = add32(mul_shift32(e, cfg.sp_m[p], cfg.sp_s[p]), mul_shift32(sub32(st.rr, rm), cfg.sd_m[p],
                                                                               cfg.sd_s[p]))
            raw = add32(raw, rshift_round(mul64(sub32(raws, raw), w), 8))
        st.fb = add32(st.fb, mul_shift32(sub32(raw, st.fb), cfg.wf_m, cfg.wf_s))
        # the sea law's wave filter (a low-pass with a notch in the wave band), blended in by the sea weight
        # (run with the automatic setting only, as the detector)
        fb = st.fb
        if cfg.weather >= WEATHER_AUTO:
            fb = add32(fb, rshift_round(mul64(sub32(_wave_filter(cfg, st), fb), w), 8))
        ilim = lshift64(lim, ISHIFT)
        # the weather helm follows the heading: fixed in the earth frame (north, east), resolved at it
        ph = heading_phase(st.heading)
        hc = sin_q14((ph + 16384) & 65535)
        hs = sin_q14(ph)
        st.integ = clamp(helm_at(st, hc, hs), -ilim, ilim)
        pre = add32(add32(ff, fb), sat32(rshift_round(st.integ, ISHIFT)))
        if turning == 0:
            s = cfg.gi_s[p] - ISHIFT
            if s >= 0:
                inc = mul_shift64(e, cfg.gi_m[p], s)
            else:
                inc = sat64(lshift64(e * cfg.gi_m[p], -s))
            if not ((pre >= lim and inc > 0) or (pre <= -lim and inc < 0)):
                helm_add(st, hc, hs, inc, ilim)
                st.integ = clamp(helm_at(st, hc, hs), -ilim, ilim)
            if w > 0:
                # the weather helm pulled towards the helm observer's, by the sea weight (at this heading)
                dh = sub32(helm, sat32(rshift_round(st.integ, ISHIFT)))
                helm_add(st, hc, hs, lshift64(mul64(dh, w), ISHIFT - PULL_SHIFT), ilim)
                st.integ = clamp(helm_at(st, hc, hs), -ilim, ilim)
        target = add32(add32(ff, fb), sat32(rshift_round(st.integ, ISHIFT)))
        if target > lim or target < -lim:
            exceeded = 1
        target = clamp(target, -lim, lim)
    # the order: at the gear's rate, and only for a change of at least order_db (no dither)
    u = st.u
    du = sub32(target, u)
    if abs32(du) >= cfg.order_db or target == 0 or target == lim or target == -lim:
        u = add32(u, clamp(du, -cfg.order_rate, cfg.order_rate))
    st.u = clamp(u, -lim, lim)
    st.order = clamp(sat16(rshift_round(st.u, FINE_SHIFT)), -st.rudder_limit, st.rudder_limit)
    return exceeded
