"""Issue 12's turn-order inputs in the core: a heading with a commanded direction, and turns by radius.

CMD_SET_HEADING_STBD / CMD_SET_HEADING_PORT: the heading to steer reached turning the named way (the long way
if need be); CMD_SET_RADIUS / CMD_SET_TURN_MODE: the planned turn's rate is U / R (U the speed through water),
still capped by the rudder-limit-derived rate. Both persist like the preset rate of turn (settings_dirty).
"""

from __future__ import annotations

import math

import pytest
from coresim import Driver
from test_core_planned import PerfectShip, _engaged, _wire

from firmware.core import io
from firmware.core.planned import turn_rate
from firmware.settings import DEFAULTS

FINE_RAD = 1e-4 / (1 << io.FINE_SHIFT)


def _turn(d: PerfectShip, cmd: int, arg: int, n: int = 40000) -> list[int]:
    """The path of the heading (0.0001 rad, unwrapped, from where the command was given) until AUTO."""
    start = len(d.track)
    d.tick(cmd, arg)
    for _ in range(n):
        if d.tick().mode == io.MODE_AUTO:
            break
    assert d.out.mode == io.MODE_AUTO
    base = d.track[start - 1]
    return [x - base for x in d.track[start:]]


@pytest.mark.parametrize("offset_deg", [30.0, 150.0, 180.0, 210.0, 330.0])
@pytest.mark.parametrize("cmd", [io.CMD_SET_HEADING_PORT, io.CMD_SET_HEADING_STBD])
def test_heading_with_a_direction_turns_the_named_way(offset_deg: float, cmd: int) -> None:
    d = _engaged()
    hts = (d.heading + _wire(offset_deg)) % io.HEADING_FULL
    path = _turn(d, cmd, hts)
    sgn = -1 if cmd == io.CMD_SET_HEADING_PORT else 1
    want = _wire(offset_deg) if sgn > 0 else _wire(offset_deg) - io.HEADING_FULL
    assert all(sgn * x >= -1 for x in path), "turned against the ordered direction"
    assert abs(path[-1] - want) <= 2, (path[-1], want)
    assert d.out.heading_to_steer == hts


def test_set_heading_still_goes_the_short_way() -> None:
    d = _engaged()
    path = _turn(d, io.CMD_SET_HEADING, (d.heading + _wire(210.0)) % io.HEADING_FULL)
    assert abs(path[-1] - (_wire(210.0) - io.HEADING_FULL)) <= 2  # 150 deg to port


def test_direction_to_the_present_heading_is_no_turn() -> None:
    d = _engaged()
    d.tick(io.CMD_SET_HEADING_PORT, d.st.pr >> io.FINE_SHIFT)
    assert d.st.rem == 0 or abs(d.st.rem) < 1 << io.FINE_SHIFT


def test_direction_from_the_reference_mid_turn() -> None:
    """A named direction counts from the reference: mid-turn to starboard, a port order reverses it."""
    d = _engaged()
    d.tick(io.CMD_CHANGE_HEADING, _wire(90.0))
    d.run(300)
    pr = d.st.pr >> io.FINE_SHIFT
    d.tick(io.CMD_SET_HEADING_PORT, (pr + _wire(10.0)) % io.HEADING_FULL)
    assert d.st.rem < -_wire(340.0) << io.FINE_SHIFT


def test_paper_law_takes_a_direction_as_a_plain_heading() -> None:
    d = Driver()  # the paper's PID
    d.run(3)
    d.tick(io.CMD_ENGAGE)
    hts = (d.heading + _wire(40.0)) % io.HEADING_FULL
    d.tick(io.CMD_SET_HEADING_PORT, hts)
    assert d.out.heading_to_steer == hts


def test_direction_ignored_in_standby() -> None:
    d = Driver(law=1)
    d.run(3)
    d.tick(io.CMD_SET_HEADING_STBD, 20000)
    assert d.out.mode == io.MODE_STANDBY and d.st.rem == 0


@pytest.mark.parametrize(("arg", "want"), [(1500, 1500), (-1500, 1500), (0, io.RADIUS_MIN),
                                           (2**31 - 1, io.RADIUS_MAX), (-(2**31), io.RADIUS_MAX),
                                           (io.RADIUS_MIN - 1, io.RADIUS_MIN)])
def test_set_radius_clamps_and_persists(arg: int, want: int) -> None:
    d = Driver(law=1)
    out = d.tick(io.CMD_SET_RADIUS, arg)
    assert out.radius == want and out.settings_dirty == 1
    assert d.run(1).settings_dirty == 0


@pytest.mark.parametrize(("arg", "mode", "dirty"), [(1, 1, 1), (0, 0, 1), (2, 0, 0), (-1, 0, 0),
                                                    (2**31 - 1, 0, 0)])
def test_turn_mode(arg: int, mode: int, dirty: int) -> None:
    d = Driver(law=1)
    out = d.tick(io.CMD_SET_TURN_MODE, arg)
    assert out.turn_mode == mode and out.settings_dirty == dirty


def test_boot_turn_mode_and_radius_from_the_settings() -> None:
    d = Driver(settings=DEFAULTS.with_changes(turn_mode=1, radius=2500), law=1)
    out = d.run(1)
    assert (out.turn_mode, out.radius) == (1, 2500)
    d = Driver(settings=DEFAULTS.with_changes(radius=10), law=1)
    assert d.run(1).radius == io.RADIUS_MIN


@pytest.mark.parametrize("stw", [100, 350, 700, 1275, 3000])
@pytest.mark.parametrize("radius", [300, 1500, 3000, 30000])
def test_radius_rate_is_speed_over_radius(stw: int, radius: int) -> None:
    d = Driver(law=1)
    d.stw = stw
    d.tick(io.CMD_SET_RADIUS, radius)
    d.tick(io.CMD_SET_TURN_MODE, io.TURN_RADIUS)
    got = turn_rate(d.st) / (1 << io.RQ) * FINE_RAD / 0.1  # rad/s
    want = stw * 0.01 / radius
    assert got == pytest.approx(want, rel=2e-3, abs=2e-7)


def _steady_rate(d: PerfectShip, change_deg: float) -> float:
    """The reference's largest rate in a turn, rad/s."""
    d.tick(io.CMD_CHANGE_HEADING, _wire(change_deg))
    best = 0
    for _ in range(40000):
        out = d.tick()
        best = max(best, abs(d.st.rr))
        if out.mode == io.MODE_AUTO:
            break
    return best / (1 << io.RQ) * FINE_RAD / 0.1


def test_radius_turn_reference_rate() -> None:
    """Radius mode: the reference turns at U/R; back in rate mode, at the preset rate of turn."""
    d = _engaged()
    d.stw = 700  # 7 m/s
    d.tick(io.CMD_SET_ROT, 27925)  # 0.05 deg/s, under U/R and under the rudder's cap
    d.tick(io.CMD_SET_RADIUS, 6000)  # 0.067 deg/s: under the rudder's cap at 7 m/s
    d.tick(io.CMD_SET_TURN_MODE, io.TURN_RADIUS)
    assert _steady_rate(d, 120.0) == pytest.approx(7.0 / 6000, rel=0.01)
    d.tick(io.CMD_SET_TURN_MODE, io.TURN_RATE)
    assert _steady_rate(d, 120.0) == pytest.approx(math.radians(0.05), rel=0.01)


def test_rudder_cap_still_caps_a_tight_radius() -> None:
    """R = 50 m at 12.75 m/s asks for 14.6 deg/s: the rate the rudder limit gives caps it (as it caps the
    preset rate of turn)."""
    d = _engaged()
    d.tick(io.CMD_SET_ROT, 2792527)  # 5 deg/s: the largest preset rate of turn
    cap_rot = _steady_rate(d, 170.0)
    d.tick(io.CMD_SET_RADIUS, 50)
    d.tick(io.CMD_SET_TURN_MODE, io.TURN_RADIUS)
    r = _steady_rate(d, -170.0)
    assert r < 12.75 / 50 / 5
    assert r == pytest.approx(cap_rot, rel=0.01)


def test_radius_turn_at_rest_does_not_turn_the_reference_on() -> None:
    d = _engaged()
    d.stw = 0
    d.tick(io.CMD_SET_TURN_MODE, io.TURN_RADIUS)
    d.tick(io.CMD_CHANGE_HEADING, _wire(30.0))
    d.run(200)
    assert abs(d.st.rr) <= 1 and d.out.mode == io.MODE_TURN
