"""NAV mode (issue 19, firmware/core/track.py): track control in the core.

Unit tests on the integer core (engage, the alarms, position lost, end of track, the wheel-over point) and
closed-loop tests on plant_emulator's container ship in sea state 4 with a 0.5 kn cross current
(``tests/firmware/navsim.py``: the tests' own plotter): straight legs at each working point of the
``linearized`` bank, turns on the set radius onto the new track.
"""

from __future__ import annotations

import math

import navsim  # the helper beside this file
import numpy as np
import pytest

from firmware.core import Inputs, Outputs, State, io, reset, step, track
from firmware.design.config import design_for
from firmware.settings import DEFAULTS

WIRE = 1e-4


def _setup(**settings: int) -> tuple[io.Config, State, Inputs, Outputs]:
    d = design_for("linearized", settings=DEFAULTS.with_changes(rudder_limit=1745, radius=2000, **settings))
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    return cfg, st, inp, out


def _tick(cfg: io.Config, st: State, inp: Inputs, out: Outputs, cmd: int = 0, arg: int = 0, nav: bool = True,
          xte: int = 0, dwp: int = 500000, btk: int = 0, bnx: int = 0, bnx_ok: int = 0, arrival: int = 0,
          stw: int = 700, heading: int = 0) -> None:
    inp.heading, inp.heading_fresh = heading, 1
    inp.rot, inp.rot_fresh = 0, 1
    inp.stw, inp.stw_fresh = stw, 1
    inp.rudder, inp.rudder_fresh = st.order, 1
    inp.xte_fresh = inp.nav_fresh = 1 if nav else 0
    inp.xte, inp.btk, inp.bwp, inp.dwp = xte, btk, btk, dwp
    inp.bnx, inp.bnx_ok, inp.arrival = bnx, bnx_ok, arrival
    inp.cmd, inp.cmd_arg = cmd, arg
    step(cfg, st, inp, out)


def test_atan2_by_cordic_is_within_5e4_rad() -> None:
    for y, x in ((0, 1000), (1000, 1000), (-1000, 50000), (1 << 24, 1000), (-(1 << 24), 1 << 24), (3, 1007),
                 (-7, 1 << 24), (123456, 98765)):
        got = track.atan2_fine(y, x) * WIRE / (1 << io.FINE_SHIFT)
        assert abs(got - math.atan2(y, x)) < 5e-4, (y, x, got)


def test_nav_needs_the_track_inputs_and_the_planned_law() -> None:
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV, nav=False)
    assert out.mode == io.MODE_STANDBY and out.status & io.STATUS_ENGAGE_REFUSED
    _tick(cfg, st, inp, out, io.CMD_NAV)  # from STANDBY: engages, then NAV
    assert out.mode == io.MODE_NAV and out.rudder_order_valid == 1
    cfg2, st2, inp2, out2 = _setup(law=0)
    _tick(cfg2, st2, inp2, out2, io.CMD_NAV)
    assert out2.mode == io.MODE_STANDBY and out2.status & io.STATUS_ENGAGE_REFUSED


def test_line_of_sight_steers_back_to_the_track() -> None:
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV)
    _tick(cfg, st, inp, out, xte=5000)  # 50 m right of a northbound track: steer to port
    assert io.HEADING_HALF < out.heading_to_steer < io.HEADING_FULL - 100
    _tick(cfg, st, inp, out, xte=-5000)  # left of it: to starboard
    assert 100 < out.heading_to_steer < io.HEADING_HALF


def test_position_lost_returns_to_heading_mode_holding_the_heading() -> None:
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV)
    held = out.heading_to_steer
    for _ in range(cfg.nav_timeout + 1):
        _tick(cfg, st, inp, out, nav=False)
    assert out.mode in (io.MODE_AUTO, io.MODE_TURN) and out.heading_to_steer == held
    assert out.alarms & io.ALARM_POSITION_LOST and out.alarms_unacked & io.ALARM_POSITION_LOST
    _tick(cfg, st, inp, out, io.CMD_ACK, nav=False)
    assert not out.alarms & io.ALARM_POSITION_LOST and not out.alarms_unacked & io.ALARM_POSITION_LOST


def test_end_of_track_holds_the_last_track() -> None:
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV, btk=10000)
    _tick(cfg, st, inp, out, btk=10000, arrival=io.NAV_ARRIVAL)
    assert out.mode != io.MODE_NAV and out.heading_to_steer == 10000 and out.alarms & io.ALARM_END_OF_TRACK


def test_xte_limit_low_speed_and_course_difference_alarms() -> None:
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV)
    _tick(cfg, st, inp, out, io.CMD_SET_XTE_LIMIT, 40)
    assert out.xte_limit == 40 and out.settings_dirty == 1
    _tick(cfg, st, inp, out, xte=3900)
    assert not out.alarms & io.ALARM_XTE
    _tick(cfg, st, inp, out, xte=-4100)
    assert out.alarms & io.ALARM_XTE
    _tick(cfg, st, inp, out, stw=cfg.numin - 1)
    assert out.alarms & io.ALARM_LOW_SPEED
    _tick(cfg, st, inp, out, heading=4000)  # 23 deg off the track's bearing
    assert out.alarms & io.ALARM_COURSE_DIFF


def test_course_change_warning_a_minute_before_wheel_over() -> None:
    """A 90 deg turn at 7 m/s on the 2000 m radius: the wheel-over point R tan(45) + U lead before the
    waypoint (the lead: the ship's lag ``nld`` plus half the reference's build-up of the rate U/R at its
    a_max); the warning 60 s (420 m) before it; then the turn to the next leg's bearing, to starboard."""
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV, bnx=15708, bnx_ok=1)
    rs = st.stw * st.rad_k / (1 << io.RAD_SHIFT)  # U/R, Q(RQ) fine per tick
    ramp = track.ramp_ticks(int(rs), track.amax_nav(cfg, st)) * cfg.ts_ms / 1e3
    assert 10.0 < ramp < 60.0  # s: U/R = 0.2 deg/s built up at a_max
    lead = cfg.nld[st.point] + ramp
    wo = int(round(2000 + 7 * lead))  # m
    seen = {}
    for dist in range(wo + 700, wo - 50, -7):  # a fix a second at 7 m/s (the ground speed the log gives)
        for k in range(10):
            _tick(cfg, st, inp, out, nav=k == 0, dwp=dist * 100, bnx=15708, bnx_ok=1)
            for bit in (io.ALARM_COURSE_CHANGE, io.ALARM_WHEEL_OVER):
                if out.alarms & bit and bit not in seen:
                    seen[bit] = dist
    assert abs(seen[io.ALARM_COURSE_CHANGE] - (wo + 420)) <= 15
    assert abs(seen[io.ALARM_WHEEL_OVER] - wo) <= 15
    assert out.heading_to_steer == 15708 and out.status & io.STATUS_TURNING and out.mode == io.MODE_NAV


def test_a_heading_order_leaves_nav() -> None:
    cfg, st, inp, out = _setup()
    _tick(cfg, st, inp, out, io.CMD_NAV)
    _tick(cfg, st, inp, out, io.CMD_SET_HEADING, 1000)
    assert out.mode in (io.MODE_AUTO, io.MODE_TURN) and out.heading_to_steer == 1000


# --- closed loop: the container ship, sea state 4, 0.5 kn across the track ------------------------------

def _straight(speed: float, pure_los: bool = False) -> tuple[float, float]:
    seconds = 1500.0
    r = navsim.run([(0.0, 0.0), (speed * seconds * 1.2, 0.0)], speed=speed, seconds=seconds,
                   cfg_changes={"ni_m": (0,) * io.MAX_POINTS} if pure_los else None)
    x, t = np.array(r.xte), np.array(r.t)
    assert set(r.mode[30:]) == {io.MODE_NAV}
    return float(np.sqrt(np.mean(x[t > 300.0] ** 2))), float(np.max(np.abs(x)))


@pytest.mark.parametrize("speed", [3.5, 5.6, 8.4, 10.5])
def test_straight_leg_keeps_the_track_at_each_working_point(speed: float) -> None:
    rms, peak = _straight(speed)
    assert rms <= 10.0 and peak <= 30.0, (rms, peak)


def test_the_integral_beats_pure_line_of_sight_against_the_current() -> None:
    ilos, _ = _straight(8.4)
    los, _ = _straight(8.4, pure_los=True)
    assert los > 10.0 > ilos and los > 5 * ilos, (los, ilos)


def _turn(speed: float, change: float, radius: int = 2000) -> tuple[float, float]:
    a = math.radians(change)
    route = [(0.0, 0.0), (4000.0, 0.0), (4000.0 + 5000.0 * math.cos(a), 5000.0 * math.sin(a))]
    r = navsim.run(route, speed=speed, seconds=9000.0 / speed * 1.1, radius=radius)
    x, leg, nav = np.array(r.xte), np.array(r.leg), np.array(r.mode) == io.MODE_NAV
    sgn = 1.0 if change > 0 else -1.0
    # beyond the new track while NAV keeps it (not the drift after the end of the track, in heading mode)
    overshoot = max(0.0, float(np.max(-sgn * x[(leg == 1) & nav])))
    h = sgn * np.degrees(np.unwrap(np.array(r.heading)))
    h = h - h[0]
    mid = (h > 0.3 * abs(change)) & (h < 0.7 * abs(change))
    rr = navsim.fit_radius(list(np.array(r.north)[mid]), list(np.array(r.east)[mid]))
    assert any(m == io.MODE_NAV for m in r.mode[-100:]) or r.mode[-1] in (io.MODE_AUTO, io.MODE_TURN)
    return rr, overshoot


@pytest.mark.parametrize(("speed", "change"), [
    (5.0, 90.0), (7.0, 90.0), (8.4, -60.0), (5.0, -60.0), (8.4, 90.0), (7.0, -60.0)])
def test_turn_on_the_set_radius_onto_the_new_track(speed: float, change: float) -> None:
    r, overshoot = _turn(speed, change)
    assert abs(r - 2000.0) <= 200.0, r
    assert overshoot <= 20.0, overshoot


def test_the_float_twin_keeps_the_track_as_the_core() -> None:
    """firmware/twin.py's NAV mode (floats) on the same leg and turn: the same figures within a few metres."""
    route = [(0.0, 0.0), (4000.0, 0.0), (4000.0, 5000.0)]
    runs = [navsim.run(route, speed=7.0, seconds=1100.0, radius=2000, twin=tw) for tw in (False, True)]
    (xc, lc), (xt, lt) = ((np.array(r.xte), np.array(r.leg)) for r in runs)
    assert set(runs[1].mode[30:]) == {io.MODE_NAV}
    for leg in (0, 1):
        rc = float(np.sqrt(np.mean(xc[lc == leg] ** 2)))
        rt = float(np.sqrt(np.mean(xt[lt == leg] ** 2)))
        assert abs(rc - rt) <= max(3.0, 0.3 * rc), (leg, rc, rt)


def _route_overshoots(turns: tuple[tuple[float, float], ...], seed: int,
                      current_set: float | None = 0.0) -> list[float]:
    """The route of ``turns`` ((turn deg, leg m), the first leg's turn 0) at 7 m/s on the 2000 m radius: the
    overshoot of each new track, from the plotter's switch to it until the next turn's wheel-over point."""
    pts, b = [(0.0, 0.0)], 0.0
    for turn, length in turns:
        b += math.radians(turn)
        pts.append((pts[-1][0] + length * math.cos(b), pts[-1][1] + length * math.sin(b)))
    seconds = sum(length for _, length in turns) / 7.0 * 1.05
    r = navsim.run(pts, speed=7.0, seconds=seconds, radius=2000, current_set=current_set, seed=seed)
    x, leg, ntr = np.array(r.xte), np.array(r.leg), np.array(r.ntr)
    nav, k = np.array(r.mode) == io.MODE_NAV, np.arange(len(r.xte))
    out = []
    for i in range(1, len(turns)):
        start = int(np.flatnonzero(leg == i)[0])
        done = int(np.flatnonzero((ntr != track.NTR_TURN) & (k > start))[0])  # this turn ended
        nxt = np.flatnonzero((ntr == track.NTR_TURN) & (k > done))  # the next one's wheel-over
        m = (k >= start) & (k < (int(nxt[0]) if nxt.size else len(x))) & (leg == i) & nav
        out.append(max(0.0, float(np.max(-math.copysign(1.0, turns[i][0]) * x[m]))))
    return out


def _two_turns(seed: int) -> list[float]:
    """A route of two turns in a row (+30 deg after a 3 km leg, then -60 deg after 5 km) with the 0.5 kn
    current along the first leg (bench/bench_nav.py's route has it along its legs 1-3)."""
    return _route_overshoots(((0.0, 3000.0), (30.0, 5000.0), (-60.0, 3000.0)), seed)


@pytest.mark.parametrize("seed", [19, 42])
def test_consecutive_turns_with_a_current_along_the_legs(seed: int) -> None:
    """Issue 19: each turn of bench_nav's route follows another; what made them overshoot was the current
    along the old leg (the plotter's distance to go gives it: track._along_current), which the old leg's
    cross-track integral does not see, and the ship's drift angle in the turn. Main a11cb61: 28-30 and
    28-33 m."""
    over = _two_turns(seed)
    assert max(over) <= 20.0, over


@pytest.mark.parametrize("seed", [19, 42])
def test_bench_nav_route_takes_each_new_track_within_20_m(seed: int) -> None:
    """Issue 19: bench/bench_nav.py's route (4 legs of 5 km, +90, +30, -60 deg; 0.5 kn set east: across the
    first leg, along the second, 30 deg off the last two), each new track taken with <= 20 m overshoot. Main
    dbf2c16: 10.9 / 23.0 / 27.2 m (seed 19), 5.9 / 23.6 / 23.1 m (seed 42): the wheel-over point from the
    active point's a_max (the reference builds its rate up 1.44 times slower at 7 m/s than at the point's
    8.4 m/s: the turn began 60 m late) and the drift angle 0.3 nld r (the ship's is 0.38 L / R, 2.4 times
    that) left the ship 20-45 m beyond the arc through the turn (track.amax_nav, track.turn_step)."""
    over = _route_overshoots(((0.0, 5000.0), (90.0, 5000.0), (30.0, 5000.0), (-60.0, 5000.0)), seed,
                             current_set=None)
    assert max(over) <= 20.0, over


def _slowing_turn(seed: int) -> tuple[float, float, float]:
    """stand/scenarios/track-sea4-current's turn in navsim: 7 m/s east, 0.5 kn setting north (across), the
    +90 deg turn onto south on 1500 m, the telegraph to 4.5 m/s when the ship is three quarters round, on
    issue 12's resonator sea, the plotter's arrival circle at the turn 721 m (the stand's, plotarc). Legs of
    6 km (the scenario's 20 km cut short). Returns the radius fitted over 30-70 % of the heading change, the
    overshoot of the new track (the farthest beyond it once crossed, within 3 R of the waypoint) and the
    largest distance from the new track on its straight part (from R + 500 m after the waypoint)."""
    leg = 6000.0
    pts = [(0.0, 0.0), (0.0, leg), (-leg, leg)]
    t_slow = 880.0  # the scenario's 48:00, its first leg 20 km: 200 s before the reference's turn ends
    r = navsim.run(pts, speed=7.0, seconds=t_slow + leg / 4.5 + 60.0, radius=1500, current_set=0.0, seed=seed,
                   wave_model="resonator", speed_orders={t_slow: 4.5}, arrival_radius=721.0)
    n, e, t = np.array(r.north), np.array(r.east), np.array(r.t)
    h = np.unwrap(np.array(r.heading))
    frac = (h - math.pi / 2) / (math.pi / 2)
    mid = (frac >= 0.3) & (frac <= 0.7) & (t > 300.0)
    radius = navsim.fit_radius(list(e[mid]), list(n[mid]))
    beyond = e - leg  # east of the new (southbound) track: beyond it, on the turn's outside
    new = (n < 0.0) & (n > -4500.0) & (t > 300.0)
    crossed = np.flatnonzero(new & (beyond >= 0.0))
    over = float(np.max(beyond[crossed[0]:][new[crossed[0]:]])) if crossed.size else 0.0
    straight = float(np.max(np.abs(beyond[(n < -2000.0) & (n > -leg)])))
    return radius, max(0.0, over), straight


@pytest.mark.parametrize("seed", [19, 7])
def test_turn_in_sea_state_4_with_a_cross_current_and_slowing_keeps_the_arc(seed: int) -> None:
    """Issue 19, track-sea4-current (README): the turn on the set radius within 10 %, the new track taken
    with <= 20 m overshoot, its straight part within 30 m. The arc's rate correction at k about 20 all
    through the turn (main e52b4c2) swung the rate between U/4R and 4 U/R (its loop time constant D / (k U
    sin rho), 3 s, against the reference's build-up and the ship's lag of tens of seconds): the track bent
    off the arc, the turn ended off the new track and the line of sight's integral wound up coming back
    (main: seed 19 +8.8 %, 64 m overshoot; the stand's run +29.2 %, 40.2 m, 39.4 m). k is now about 5 until
    the last 30 deg of the turn, 20 within them (track.turn_step)."""
    radius, over, straight = _slowing_turn(seed)
    assert abs(radius - 1500.0) <= 150.0, radius
    assert over <= 20.0, over
    assert straight <= 30.0, straight
