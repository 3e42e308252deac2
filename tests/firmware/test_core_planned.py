"""The planned law's reference model and order (firmware/core/planned.py), driven through the core's step.

A "perfect ship" follows the reference exactly (heading = setpoint each tick): the reference alone is then
on trial: no overshoot of the target, the ordered direction, rate and acceleration limits, frozen heading.
"""

from __future__ import annotations

import pytest
from coresim import Driver

from firmware.core import io
from firmware.core.angle import diff_fine

DEG = 174.53292519943295  # 0.0001 rad per degree


def _wire(deg: float) -> int:
    return int(round(deg * DEG))


class PerfectShip(Driver):
    """The heading follows the reference exactly (one tick late), as a ship that can do what is planned."""

    def __init__(self, **kw) -> None:  # type: ignore[no-untyped-def]
        super().__init__(law=1, **kw)
        self.track: list[int] = []  # unwrapped heading travelled since engage, 0.0001 rad

    def tick(self, cmd: int = 0, arg: int = 0, overrun: int = 0) -> io.Outputs:
        out = super().tick(cmd, arg, overrun)
        if out.mode in (io.MODE_AUTO, io.MODE_TURN):
            d = diff_fine(out.setpoint << io.FINE_SHIFT, self.heading << io.FINE_SHIFT) >> io.FINE_SHIFT
            self.heading = (self.heading + d) % io.HEADING_FULL
            self.track.append((self.track[-1] if self.track else 0) + d)
        return out


def _engaged(**kw) -> PerfectShip:  # type: ignore[no-untyped-def]
    d = PerfectShip(**kw)
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.run(5)
    return d


@pytest.mark.parametrize("change", [10.0, 45.0, 90.0, 135.0, 179.0, -10.0, -90.0, -179.0])
def test_reference_arrives_without_overshoot(change: float) -> None:
    d = _engaged()
    start = len(d.track)
    d.tick(io.CMD_CHANGE_HEADING, _wire(change))
    for _ in range(20000):
        if d.tick().mode == io.MODE_AUTO:
            break
    assert d.out.mode == io.MODE_AUTO
    path = [x - d.track[start - 1] for x in d.track[start:]]
    sgn = 1 if change > 0 else -1
    assert max(sgn * x for x in path) <= abs(_wire(change)) + 1, "the reference passed the target"
    assert abs(path[-1] - _wire(change)) <= 1
    # monotonic: the reference never turns back
    assert all(sgn * (b - a) >= 0 for a, b in zip(path, path[1:], strict=False))
    d.run(50)
    assert d.out.mode == io.MODE_AUTO and d.out.heading_to_steer == d.out.setpoint


def test_rate_and_acceleration_limits() -> None:
    d = _engaged()
    d.tick(io.CMD_CHANGE_HEADING, _wire(120.0))
    rates = []
    for _ in range(4000):
        d.tick()
        rates.append(d.st.rr)
    rmax = (d.st.rot_step << io.RQ)
    assert max(abs(r) for r in rates) <= rmax
    cfg, p = d.cfg, d.st.point
    amax = max(1, (d.st.rudder_limit * cfg.am_m[p] + (1 << (cfg.am_s[p] - 1))) >> cfg.am_s[p])
    steps = [abs(b - a) for a, b in zip(rates, rates[1:], strict=False)]
    # the rate changes by at most a_max per tick, except the last step onto the target (arrival)
    assert sorted(steps)[-2] <= amax


def test_relative_changes_turn_the_way_ordered_beyond_180() -> None:
    """Three +90 deg presses within 20 s: 270 deg to starboard, not 90 to port."""
    d = _engaged()
    start = d.track[-1]
    for _ in range(3):
        d.tick(io.CMD_CHANGE_HEADING, _wire(90.0))
        d.run(99)
    for _ in range(20000):
        if d.tick().mode == io.MODE_AUTO:
            break
    moved = [x - start for x in d.track]
    assert min(moved) >= 0, "turned to port"
    assert abs(moved[-1] - _wire(270.0)) <= 3


def test_two_presses_of_minus_100_turn_200_to_port() -> None:
    d = _engaged()
    start = d.track[-1]
    d.tick(io.CMD_CHANGE_HEADING, _wire(-100.0))
    d.run(50)
    d.tick(io.CMD_CHANGE_HEADING, _wire(-100.0))
    for _ in range(20000):
        if d.tick().mode == io.MODE_AUTO:
            break
    moved = [x - start for x in d.track]
    assert max(moved) <= 0, "turned to starboard"
    assert abs(moved[-1] + _wire(200.0)) <= 3


def test_absolute_heading_short_way_and_180_to_starboard() -> None:
    d = _engaged()
    h0 = d.heading
    d.tick(io.CMD_SET_HEADING, (h0 + io.HEADING_HALF) % io.HEADING_FULL)  # exactly 180 deg
    assert d.st.rem > 0  # starboard
    d.tick(io.CMD_SET_HEADING, (h0 - _wire(100.0)) % io.HEADING_FULL)
    assert d.st.rem < 0  # port, the short way
    d.tick(io.CMD_SET_HEADING, (h0 + _wire(170.0)) % io.HEADING_FULL)
    assert d.st.rem > 0


def test_repeated_presses_capped_at_one_turn() -> None:
    d = _engaged()
    for _ in range(6):
        d.tick(io.CMD_CHANGE_HEADING, _wire(90.0))
    assert 0 < d.st.rem <= io.REM_MAX
    # the heading to steer is where the remaining angle ends
    end = (d.st.pr + d.st.rem) % io.FULL_FINE
    assert abs(diff_fine(end, d.out.heading_to_steer << io.FINE_SHIFT)) < (1 << io.FINE_SHIFT)


def test_order_moves_at_the_gear_rate() -> None:
    d = Driver(law=1)
    d.follow = False
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.heading = (d.heading + _wire(30.0)) % io.HEADING_FULL  # a 30 deg error at once
    orders = [d.tick().rudder_order for _ in range(300)]
    per_tick = (d.cfg.order_rate >> io.FINE_SHIFT) + 1
    assert max(abs(b - a) for a, b in zip(orders, orders[1:], strict=False)) <= per_tick
    assert orders[-1] < -1000  # to port, against the error, and it gets there


def test_frozen_heading_mid_turn_reference_stops_and_restarts() -> None:
    d = _engaged()
    d.tick(io.CMD_CHANGE_HEADING, _wire(60.0))
    d.run(600)
    assert d.out.mode == io.MODE_TURN
    d.send_heading = False  # heading lost mid-turn
    d.run(20)
    assert d.out.alarms & io.ALARM_HEADING_LOST
    sp = d.out.setpoint
    orders = [d.tick().rudder_order for _ in range(200)]
    assert d.out.setpoint == sp, "the reference stops where the ship was last seen"
    assert orders[-1] == 0  # midships
    per_tick = (d.cfg.order_rate >> io.FINE_SHIFT) + 1
    # recovery: the ship went on 5 deg meanwhile; the reference restarts there, no order step
    d.heading = (d.heading + _wire(5.0)) % io.HEADING_FULL
    d.send_heading = True
    d.rot = 167552  # 0.3 deg/s
    seq = [0] + [d.tick().rudder_order for _ in range(100)]
    assert abs(diff_fine(d.out.setpoint << io.FINE_SHIFT, d.heading << io.FINE_SHIFT)) < _wire(1.0) << 12
    assert max(abs(b - a) for a, b in zip(seq, seq[1:], strict=False)) <= per_tick
    for _ in range(20000):
        if d.tick().mode == io.MODE_AUTO:
            break
    assert d.out.heading_to_steer == d.out.setpoint  # the turn completed to the ordered heading


def test_weather_deadband_levels() -> None:
    from firmware.settings import DEFAULTS

    d = Driver(law=1, settings=DEFAULTS.with_changes(weather=4))  # 1 deg deadband
    d.follow = False
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.heading = (d.heading + _wire(0.8)) % io.HEADING_FULL  # inside the deadband: the rudder stays
    assert all(d.tick().rudder_order == 0 for _ in range(200))
    d.heading = (d.heading + _wire(1.0)) % io.HEADING_FULL  # outside: it answers
    d.run(200)
    assert d.out.rudder_order != 0


def test_paper_law_still_selectable() -> None:
    d = Driver(law=0)
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.tick(io.CMD_CHANGE_HEADING, _wire(30.0))
    d.run(10)
    assert d.st.rem == 0 and d.st.rr == 0 and d.st.ramp != d.st.pf  # the ramp and prefilter run


def test_reference_waits_for_a_ship_that_cannot_follow() -> None:
    """The rudder at its limit in the turning direction: the reference rate comes down to the ship's measured
    rate (here none: the ship does not turn), so the reference does not run away and no off-heading alarm is
    raised by the plan itself (the ship lags it by what it planned before the rudder saturated)."""
    from firmware.settings import DEFAULTS

    d = Driver(law=1, settings=DEFAULTS.with_changes(rudder_limit=300))  # 1.7 deg: saturates at once
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.tick(io.CMD_CHANGE_HEADING, _wire(60.0))
    lags = []
    for _ in range(3000):
        out = d.tick()
        lag = diff_fine(out.setpoint << io.FINE_SHIFT, d.heading << io.FINE_SHIFT)
        lags.append(abs(lag) >> io.FINE_SHIFT)
    assert out.rudder_order >= 250  # at (or just below) the limit all along
    assert max(lags) < _wire(5.0)
    assert not out.alarms & io.ALARM_OFF_HEADING
    assert d.st.rem > 0 and out.mode == io.MODE_TURN  # the turn is still to do


def test_feedforward_and_limits_follow_the_speed_not_the_switch() -> None:
    """law-turn: the model the reference and the feedforward use is interpolated in the measured speed
    between the working points (speed_segment / at_speed): exact at a point's speed, halfway between two
    points the mean, clamped beyond the ends, the active point when the speed log is lost. The speed is the
    filtered one (``st.vf``, planned.speed_filter, core change 13)."""
    from firmware.core.planned import VF_Q, at_speed, speed_segment

    d = Driver(bank="linearized", law=1)
    cfg, st = d.cfg, d.st
    us = cfg.us[: cfg.n_points]
    assert list(us) == [350, 560, 840, 1050]
    d.run(3)
    x = 1 << 20
    for i, u in enumerate(us):
        st.vf = u << VF_Q
        here = at_speed(x, cfg.fr_m, cfg.fr_s, speed_segment(cfg, st))
        assert here == at_speed(x, cfg.fr_m, cfg.fr_s, i << 16)
    st.vf = ((us[1] + us[2]) // 2) << VF_Q
    seg = speed_segment(cfg, st)
    assert seg >> 16 == 1 and abs((seg & 0xFFFF) - 2048) <= 1
    mid = at_speed(x, cfg.fr_m, cfg.fr_s, seg)
    a, b = at_speed(x, cfg.fr_m, cfg.fr_s, 1 << 16), at_speed(x, cfg.fr_m, cfg.fr_s, 2 << 16)
    assert abs(mid - (a + b) // 2) <= 2 and b < mid < a  # 1/K falls with the speed
    st.vf = 100 << VF_Q
    assert speed_segment(cfg, st) == 0
    st.vf = 2000 << VF_Q
    assert speed_segment(cfg, st) == 3 << 16
    st.stw_age = cfg.stw_timeout + 1
    assert speed_segment(cfg, st) == st.point << 16


def test_cruising_rate_does_not_chase_the_speed_logs_noise() -> None:
    """Issue 12, law-turns-065's chatter at the rudder limit: the reference's r_max follows the measured speed
    (core change 6), and the speed log's noise (0.02 m/s, 0.01 m/s steps, 1 Hz) moved r_max by several
    a_max per sample; the reference rate chased each jump at a_max, and each such tick put the acceleration
    feedforward (30 % of the rudder limit) on the order. Now r_max follows the speed low-passed over
    tau_v = 20 s (planned.speed_filter) and, cruising, the rate closes its gap to r_max by 1/2**CRUISE_SHIFT
    a tick: a 180 deg turn at 0.65 U_nom with a noisy log changes the rate by well under a_max per tick once
    it cruises (before: a_max, every few ticks)."""
    import random

    from firmware.core.planned import at_speed, speed_segment

    class RateShip(PerfectShip):
        def tick(self, cmd: int = 0, arg: int = 0, overrun: int = 0) -> io.Outputs:
            h0 = self.heading
            out = super().tick(cmd, arg, overrun)
            d = diff_fine(self.heading << io.FINE_SHIFT, h0 << io.FINE_SHIFT) >> io.FINE_SHIFT
            self.rot = d * 32000  # 0.0001 rad per 0.1 s tick in 3.125e-8 rad/s
            return out

    from firmware.settings import DEFAULTS

    rng = random.Random(5)
    d = RateShip(bank="linearized", settings=DEFAULTS.with_changes(rudder_limit=_wire(10.0)))
    d.stw = 420  # 4.2 m/s: the rudder limit's r_max under the preset rate of turn (as in law-turns-065)
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.run(50)
    d.tick(io.CMD_CHANGE_HEADING, _wire(-179.0))
    steps: list[int] = []
    amaxes: list[int] = []
    rr = d.st.rr
    for k in range(6000):
        if k % 10 == 0:
            d.stw = 420 + rng.choice((-3, -2, -1, 0, 0, 1, 2, 3))
        d.tick()
        cfg, st = d.cfg, d.st
        seg = speed_segment(cfg, st)
        rmax = at_speed(st.rudder_limit, cfg.rm_m, cfg.rm_s, seg)
        amax = at_speed(st.rudder_limit, cfg.am_m, cfg.am_s, seg)
        if k > 2500 and abs(st.rem) > 100 * abs(rmax >> io.RQ):  # cruising, far from the braking curve
            steps.append(abs(st.rr - rr))
            amaxes.append(amax)
        rr = st.rr
    assert len(steps) > 1000
    worst = max(s / a for s, a in zip(steps, amaxes, strict=True))
    assert worst <= 0.25, worst  # before: 1.0 (a_max)


def test_brake_planned_at_the_speed_the_ship_will_have() -> None:
    """Issue 12, the crossing's start: the -30.4 deg change is ordered as the ship slows from 7.0 m/s to
    harbour speed (2.8 m/s). The reference's braking curve sqrt(2 a_max |rem|) took a_max at the filtered
    speed of each tick: as the speed fell during the brake the curve shrank faster than a_max let the rate
    fall, and the reference reached its target still turning at 0.12 deg/s, stopping in one tick (the ship
    on its rudder stop went 1.8 deg past). Now the brake is planned with a_max at the speed extrapolated
    from the trend to the end of the brake (planned._brake_accel): the reference arrives almost at rest.
    A steady speed (a trend within TREND_DB: a turn's own loss of speed) plans with a_max as before."""
    import math

    from firmware.core.planned import TREND_DB, _brake_accel, at_speed, speed_segment
    from firmware.settings import DEFAULTS

    d = PerfectShip(bank="linearized", settings=DEFAULTS.with_changes(rudder_limit=_wire(10.0)))
    d.stw = 700
    d.run(5)
    d.tick(io.CMD_ENGAGE)
    d.run(50)
    d.tick(io.CMD_CHANGE_HEADING, _wire(-30.4))
    last = 0
    for k in range(1, 12000):
        d.stw = int(round(280 + 420 * math.exp(-k * 0.1 / 200.0)))  # the container ship's slow-down
        rr = d.st.rr
        out = d.tick()
        if d.st.rem == 0:
            last = rr
            break
    assert out.mode == io.MODE_AUTO and d.st.rem == 0
    deg_s = abs(last) / 2**io.RQ * 1e-4 / 2**io.FINE_SHIFT / d.design.ts * 180.0 / math.pi
    assert deg_s < 0.02, deg_s  # main: 0.116 deg/s (the reference stopped from it in one tick)
    path = [x - d.track[0] for x in d.track]
    assert min(path) >= _wire(-30.4) - 1 - path[0], "the reference passed the target"
    cfg, st = d.cfg, d.st
    st.vf = 500 << 8  # 5 m/s: between working points 1 and 2
    amax = at_speed(st.rudder_limit, cfg.am_m, cfg.am_s, speed_segment(cfg, st))
    rmax = at_speed(st.rudder_limit, cfg.rm_m, cfg.rm_s, speed_segment(cfg, st))
    st.rr = rmax
    st.vf2 = st.vf + TREND_DB
    assert _brake_accel(cfg, st, amax, 1000, rmax) == amax  # within the deadband: a_max
    st.vf2 = st.vf + TREND_DB + (100 << 8)  # falling by 1 m/s a tau: planned lower
    assert _brake_accel(cfg, st, amax, 1000, rmax) < amax
