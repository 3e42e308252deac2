"""The frozen-heading plausibility check: bit-identical fresh headings while the ship must be turning."""

from __future__ import annotations

import pytest
from coresim import Driver

from firmware.core import io, step
from firmware.design.config import design_for

HF, HL = io.ALARM_HEADING_FROZEN, io.ALARM_HEADING_LOST


class FreezeDriver(Driver):
    """Driver with a rate-of-turn input (3.125e-8 rad/s) and no gear (rudder feedback set by the test)."""

    def __init__(self) -> None:
        super().__init__()
        self.rot = 0
        self.follow = False

    def tick(self, cmd: int = 0, arg: int = 0, overrun: int = 0) -> io.Outputs:
        i = self.inp
        i.heading, i.heading_fresh = self.heading, int(self.send_heading)
        i.stw, i.stw_fresh = self.stw, 1
        i.rudder, i.rudder_fresh = self.rudder, 1
        i.rot, i.rot_fresh = self.rot, 1
        i.cmd, i.cmd_arg, i.overrun = cmd, arg, overrun
        step(self.cfg, self.st, i, self.out)
        return self.out


def _engaged() -> FreezeDriver:
    d = FreezeDriver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    return d


def test_window_is_five_seconds_of_ticks() -> None:
    assert design_for("paper", ts=0.1).config.freeze_window == 50
    assert design_for("paper", ts=0.02).config.freeze_window == 250  # fits the C uint8
    assert design_for("paper", ts=0.5).config.freeze_window == 10
    assert design_for("paper", ts=1.0).config.freeze_window == 5


@pytest.mark.parametrize("rudder, rot", [(1500, 0), (-1500, 0), (0, 40000), (0, -40000)])
def test_detects_a_frozen_heading_during_a_turn(rudder: int, rot: int) -> None:
    d = _engaged()
    d.tick(io.CMD_CHANGE_HEADING, 3000)
    d.rudder, d.rot = rudder, rot  # the ship must be turning: rudder over (8.6 deg) or 0.07 deg/s
    d.run(d.cfg.freeze_window - 1)  # the same fresh heading for 4.9 s: not yet
    assert not d.out.alarms & (HF | HL)
    assert d.out.rudder_order != 0
    out = d.tick()
    assert out.alarms & HF and out.alarms & HL  # frozen: treated as heading lost, with its own bit
    assert out.alarms_unacked & HF
    assert out.rudder_order == 0 and out.rudder_order_valid == 1  # midships
    assert out.status & io.STATUS_INTEGRATOR_FROZEN
    assert not out.status & io.STATUS_HEADING_VALID
    integ = d.st.integ
    d.rudder, d.rot = 0, 0  # the rudder back at midships, the ship stops turning: still frozen
    d.run(300)
    assert d.out.alarms & HF and d.out.rudder_order == 0 and d.st.integ == integ


def test_no_false_alarm_in_steady_straight_running() -> None:
    d = _engaged()
    # constant heading, rudder near midships, rate of turn below 0.05 deg/s: 10 minutes
    for k in range(6000):
        d.rudder = (-800, 0, 800, 300)[k % 4]  # within +-4.6 deg
        d.rot = (-27925, 27925, 0, 1000)[k % 4]  # at most 0.05 deg/s
        out = d.tick()
        assert not out.alarms & (HF | HL)
        assert out.status & io.STATUS_HEADING_VALID
    # a turning ship whose heading moves by one unit (0.0001 rad) every 4.9 s is not frozen either
    d.rudder = 2000
    for _ in range(20):
        d.run(d.cfg.freeze_window - 1)
        d.heading += 1
    assert not d.out.alarms & (HF | HL)


def test_turning_must_last_the_whole_window() -> None:
    d = _engaged()
    for _ in range(40):
        d.rudder = 1500
        d.run(d.cfg.freeze_window - 1)
        d.rudder = 0  # one tick with the rudder at midships and no rate of turn restarts the window
        d.tick()
    assert not d.out.alarms & (HF | HL)


def test_stale_rate_and_rudder_do_not_count() -> None:
    d = _engaged()
    d.rot = 100000
    d.tick()
    d.rudder = 1500
    d.tick()
    i = d.inp
    for _ in range(200):  # both inputs stop arriving (their last values say "turning")
        i.heading_fresh, i.rot_fresh, i.rudder_fresh, i.stw_fresh, i.cmd = 1, 0, 0, 1, 0
        step(d.cfg, d.st, i, d.out)
    assert not d.out.alarms & HF
    assert d.out.alarms & io.ALARM_STEERING_FAILURE  # the lost feedback has its own alarm


def test_recovery_when_the_heading_moves_and_ack() -> None:
    d = _engaged()
    d.rudder = 1500
    d.run(d.cfg.freeze_window + 20)
    assert d.out.alarms & HF
    d.heading += 1  # the gyro moves again
    out = d.tick()
    assert not d.st.active & (HF | HL)
    assert out.status & io.STATUS_HEADING_VALID and not out.status & io.STATUS_INTEGRATOR_FROZEN
    assert out.alarms_unacked & HF and not out.alarms & HF  # rectified, unacknowledged: latched until ACK
    out = d.tick(io.CMD_ACK)
    assert not out.alarms & (HF | HL) and not out.alarms_unacked
    d.rudder = 0
    d.heading += 300  # control resumes: the order moves off midships toward the error
    out = d.run(5)
    assert out.rudder_order != 0


def test_ack_while_frozen_keeps_the_alarm_active() -> None:
    d = _engaged()
    d.rudder = 1500
    d.run(d.cfg.freeze_window + 5)
    out = d.tick(io.CMD_ACK)
    assert not out.alarms_unacked & HF
    assert out.alarms & HF  # active: shown until the heading moves


def test_engage_refused_on_a_frozen_heading() -> None:
    d = FreezeDriver()
    d.rudder = 2000  # STANDBY, hand steering in a turn, the gyro frozen
    d.run(d.cfg.freeze_window + 1)
    out = d.tick(io.CMD_ENGAGE)
    assert out.mode == io.MODE_STANDBY and out.status & io.STATUS_ENGAGE_REFUSED
    assert not out.alarms & HF  # alarms are raised in AUTO/TURN only, like heading lost
    d.heading += 1
    out = d.tick(io.CMD_ENGAGE)
    assert out.mode == io.MODE_AUTO
