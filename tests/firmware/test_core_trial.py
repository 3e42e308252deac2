"""The TRIAL mode (firmware/core/trial.py): the sea-trial rudder pattern, its end and its aborts."""

from __future__ import annotations

import math

import pytest
from coresim import Driver

from firmware.core import io, trial
from firmware.design.sim import NomotoShip
from firmware.twin import Twin

SECOND = 10  # ticks at Ts = 0.1 s


def _prbs_signs(n: int) -> list[int]:
    return [s for s, _ in _prbs_bits(n)]


def _prbs_bits(n: int) -> list[tuple[int, int]]:
    """(sign, level bit) of each PRBS bit: the level bit is the LFSR's TRIAL_LEVEL_BIT after the step."""
    lf, out = trial.TRIAL_SEED, []
    for _ in range(n):
        b = ((lf >> 6) ^ (lf >> 5)) & 1
        lf = ((lf << 1) | b) & 127
        out.append((1 if b else -1, 1 if lf & trial.TRIAL_LEVEL_BIT else 0))
    return out


class Ship:
    """The core steering a first-order Nomoto ship (the paper's steering machine), every sample fresh."""

    def __init__(self, law: int = 1, K: float = 0.12, T: float = 98.0, helm: float = 0.0) -> None:
        self.d = Driver(law=law)
        self.d.follow = False
        self.ship = NomotoShip(K=K, T=T, psi=1.0)
        self.helm = helm  # a constant weather helm (rudder-equivalent disturbance), rad
        self.lost = False

    def tick(self, cmd: int = 0, arg: int = 0) -> io.Outputs:
        d = self.d
        d.send_heading = not self.lost
        d.heading = round(self.ship.psi * 1e4) % io.HEADING_FULL
        d.rot = round(self.ship.r / 3.125e-8)
        d.rudder = round(self.ship.delta * 1e4)
        out = d.tick(cmd, arg)
        if out.rudder_order_valid:
            self.ship.order = out.rudder_order / 1e4
        self.ship.advance(0.1, self.helm)
        return out

    def engaged(self, settle_s: int = 120) -> None:
        self.tick(io.CMD_ENGAGE)
        for _ in range(settle_s * SECOND):
            self.tick()
        assert self.d.out.mode == io.MODE_AUTO


def test_trial_prbs_relay_midships_then_standby_by_itself() -> None:
    s = Ship(helm=math.radians(-1.5))  # weather helm: the hold settles about +1.5 deg of rudder
    s.engaged(300)
    bias = round(s.d.st.integ / (1 << (io.ISHIFT + io.FINE_SHIFT)))
    assert 200 < bias < 320
    out = s.tick(io.CMD_TRIAL, 0)
    assert out.mode == io.MODE_TRIAL and out.rudder_order_valid == 1
    held = out.setpoint
    orders, modes, excursion = [out.rudder_order], [out.mode], 0
    for _ in range(700 * SECOND):
        out = s.tick()
        orders.append(out.rudder_order)
        modes.append(out.mode)
        if out.mode == io.MODE_TRIAL:
            assert out.setpoint == held
            excursion = max(excursion, abs(out.heading_error))
    # the PRBS: +-1 deg about the weather helm, 30 s per bit, the LFSR's signs (the bound never reached)
    hold = trial.TRIAL_HOLD_S * SECOND
    signs = _prbs_signs(trial.TRIAL_BITS)
    for i, sign in enumerate(signs):
        seg = orders[i * hold + 2: (i + 1) * hold - 1]
        assert set(seg) == {bias + sign * trial.TRIAL_AMP}, i
    # then the relay at 10 deg, then midships, then STANDBY by itself within 10 minutes
    relay = orders[trial.TRIAL_BITS * hold + 1]
    assert abs(relay - bias) == trial.TRIAL_RELAY_AMP
    end = modes.index(io.MODE_STANDBY)
    assert end <= 600 * SECOND
    assert all(m == io.MODE_TRIAL for m in modes[:end])
    assert set(orders[end - trial.TRIAL_END_S * SECOND + 1: end]) == {0}
    assert modes[end:] == [io.MODE_STANDBY] * (len(modes) - end)
    assert excursion < math.radians(30) * 1e4
    assert s.d.out.rudder_order_valid == 0


def test_trial_heading_excursion_bounded_by_inverting_the_bit() -> None:
    s = Ship(K=0.2, T=70.0)  # a quick ship at 2 deg: four 30 s bits to starboard would turn it 30 deg
    s.engaged()
    s.tick(io.CMD_TRIAL, 350)
    worst = 0
    flipped = 0
    signs = _prbs_signs(trial.TRIAL_BITS)
    while s.d.out.mode == io.MODE_TRIAL and s.d.st.tph == trial.TRIAL_PRBS:
        out = s.tick()
        worst = max(worst, abs(out.heading_error))
        flipped += s.d.st.tph == trial.TRIAL_PRBS and s.d.st.tsg != signs[s.d.st.tbit]
    assert flipped > 0  # the bound was reached: bits inverted
    assert worst < 2 * trial.TRIAL_BOUND  # the bound, plus what the ship overshoots by after the flip


@pytest.mark.parametrize("mode_before", ["standby", "turn"])
def test_trial_refused_outside_auto(mode_before: str) -> None:
    s = Ship()
    if mode_before == "turn":
        s.engaged(10)
        s.tick(io.CMD_CHANGE_HEADING, 3000)
        assert s.tick().mode == io.MODE_TURN
    out = s.tick(io.CMD_TRIAL, 0)
    assert out.mode != io.MODE_TRIAL


def test_trial_refused_without_heading() -> None:
    s = Ship()
    s.engaged(10)
    s.lost = True
    for _ in range(s.d.cfg.heading_timeout + 1):
        s.tick()
    assert s.tick(io.CMD_TRIAL, 0).mode == io.MODE_AUTO


def _in_trial(law: int = 1) -> Ship:
    s = Ship(law=law, helm=math.radians(-2.0))
    s.engaged(200)
    assert s.tick(io.CMD_TRIAL, 350).mode == io.MODE_TRIAL
    for _ in range(45 * SECOND):
        s.tick()
    assert s.d.out.rudder_order != 0
    return s


def _aborts_to_standby(s: Ship) -> None:
    end = trial.TRIAL_END_S * SECOND
    seen = []
    for _ in range(end + 2):
        out = s.tick()
        seen.append((out.mode, out.rudder_order, out.rudder_order_valid))
    # the abort's tick and TRIAL_END_S less one tick more of midships, then STANDBY (no order)
    assert all(m == (io.MODE_TRIAL, 0, 1) for m in seen[: end - 2])
    assert seen[end - 2] == (io.MODE_STANDBY, 0, 0)


@pytest.mark.parametrize("law", [0, 1])
def test_heading_lost_aborts_midships_then_standby(law: int) -> None:
    s = _in_trial(law)
    s.lost = True
    for _ in range(s.d.cfg.heading_timeout):
        s.tick()
    out = s.tick()
    assert out.mode == io.MODE_TRIAL and out.rudder_order == 0
    assert out.alarms & io.ALARM_HEADING_LOST
    _aborts_to_standby(s)


@pytest.mark.parametrize("cmd", [io.CMD_STANDBY, io.CMD_SET_HEADING, io.CMD_CHANGE_HEADING, io.CMD_TRIAL])
def test_steering_command_aborts_midships_then_standby(cmd: int) -> None:
    s = _in_trial()
    hts = s.d.out.heading_to_steer
    out = s.tick(cmd, 1000)
    assert out.mode == io.MODE_TRIAL and out.rudder_order == 0
    assert out.heading_to_steer == hts  # the command did nothing else
    _aborts_to_standby(s)


def test_engage_and_override_leave_the_trial_at_once_ack_does_not() -> None:
    s = _in_trial()
    assert s.tick(io.CMD_ACK).mode == io.MODE_TRIAL
    assert s.tick(io.CMD_SET_RUDDER_LIMIT, 3000).mode == io.MODE_TRIAL
    out = s.tick(io.CMD_ENGAGE)
    assert out.mode == io.MODE_AUTO and out.heading_to_steer == s.d.heading
    s2 = _in_trial()
    out = s2.tick(io.CMD_OVERRIDE_RUDDER, 500)
    assert out.mode == io.MODE_OVERRIDE and out.rudder_order == 500


def test_amplitude_argument_clamped() -> None:
    # a negative argument: the two-level PRBS, its (lower) amplitude kept negative
    for arg, amp in ((0, trial.TRIAL_AMP), (10, trial.TRIAL_AMP_MIN), (-400, -400),
                     (-10, -trial.TRIAL_AMP_MIN), (40000, trial.TRIAL_AMP_MAX), (350, 350),
                     (-40000, -trial.TRIAL_AMP_MAX),
                     (-2147483648, -trial.TRIAL_AMP_MAX)):
        s = Ship()
        s.engaged(10)
        s.tick(io.CMD_TRIAL, arg)
        assert s.d.st.tamp == amp


def test_two_level_prbs_two_amplitudes_in_one_trial() -> None:
    """CMD_TRIAL with -amplitude: each 30 s bit at the amplitude or three times it (the LFSR's level bit),
    both signs at both levels, then the relay and the end as before, within 10 minutes."""
    s = Ship(helm=math.radians(-1.5))
    s.engaged(300)
    bias = round(s.d.st.integ / (1 << (io.ISHIFT + io.FINE_SHIFT)))
    out = s.tick(io.CMD_TRIAL, -100)  # 0.57 deg and 1.7 deg (the heading bound never reached)
    assert out.mode == io.MODE_TRIAL
    orders, modes = [out.rudder_order], [out.mode]
    for _ in range(600 * SECOND):
        out = s.tick()
        orders.append(out.rudder_order)
        modes.append(out.mode)
    hold = trial.TRIAL_HOLD_S * SECOND
    levels = {0: 100, 1: 3 * 100}
    seen = set()
    for i, (sign, lv) in enumerate(_prbs_bits(trial.TRIAL_BITS)):
        seg = orders[i * hold + 2: (i + 1) * hold - 1]
        assert set(seg) == {bias + sign * levels[lv]}, i
        seen.add((sign, lv))
    assert seen == {(1, 0), (1, 1), (-1, 0), (-1, 1)}
    assert sum(lv for _, lv in _prbs_bits(trial.TRIAL_BITS)) == 7  # 7 bits high, 9 low
    relay = orders[trial.TRIAL_BITS * hold + 1]
    assert abs(relay - bias) == trial.TRIAL_RELAY_AMP
    end = modes.index(io.MODE_STANDBY)
    assert end <= 600 * SECOND and s.d.out.rudder_order_valid == 0


@pytest.mark.parametrize("arg", [0, -175])
def test_twin_follows_the_core_through_a_trial(arg: int) -> None:
    s = Ship(helm=math.radians(-1.0))
    twin = Twin(s.d.design)
    cmds = {5: io.CMD_ENGAGE, 1500: io.CMD_TRIAL}
    worst = 0.0
    modes_differ = 0
    for k in range(1500 + 600 * SECOND):
        d = s.d
        heading = round(s.ship.psi * 1e4) % io.HEADING_FULL
        rudder = round(s.ship.delta * 1e4)
        rot = round(s.ship.r / 3.125e-8)
        cmd = cmds.get(k, 0)
        twin.step_si(heading * 1e-4, d.stw * 0.01, rudder * 1e-4, rot * 3.125e-8, cmd, arg)
        out = s.tick(cmd, arg)
        if twin.mode != out.mode:
            modes_differ += 1
        elif out.mode == io.MODE_TRIAL:
            worst = max(worst, abs(twin.order - out.rudder_order * 1e-4))
    assert modes_differ <= 2
    assert worst < math.radians(0.05)
