"""Modes, commands, alarms and supervision of the core, each on its own."""

from __future__ import annotations

from coresim import Driver

from firmware.core import io


def test_boots_standby_and_sends_no_order() -> None:
    d = Driver()
    out = d.run(5)
    assert out.mode == io.MODE_STANDBY
    assert out.rudder_order_valid == 0
    assert out.heading_to_steer == d.heading  # preset follows the actual heading
    d.heading = 20000
    assert d.tick().heading_to_steer == 20000


def test_engage_takes_actual_heading_and_is_bumpless() -> None:
    d = Driver()
    d.rudder = 300  # helmsman left the rudder at 300 (1.7 deg)
    d.follow = False
    d.run(3)
    out = d.tick(io.CMD_ENGAGE)
    assert out.mode == io.MODE_AUTO
    assert out.heading_to_steer == d.heading
    assert out.rudder_order == 300
    assert out.rudder_order_valid == 1


def test_engage_refused_without_heading() -> None:
    d = Driver()
    d.send_heading = False
    out = d.tick(io.CMD_ENGAGE)
    assert out.mode == io.MODE_STANDBY
    assert out.status & io.STATUS_ENGAGE_REFUSED


def test_set_heading_turns_at_preset_rate() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    out = d.tick(io.CMD_SET_HEADING, d.heading + 5000)
    assert out.mode == io.MODE_TURN
    assert out.heading_to_steer == d.heading + 5000
    d.follow = False
    d.run(100)
    assert d.out.rudder_order > 0  # starboard
    # the setpoint moves at no more than the preset rate (0.3 deg/s = 52.4 wire units/s) over 10 s
    assert 0 < d.out.setpoint - d.heading <= 524 + 2


def test_change_heading_wraps_through_north() -> None:
    d = Driver()
    d.heading = 62000
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    out = d.tick(io.CMD_CHANGE_HEADING, 2000)
    assert out.heading_to_steer == 62000 + 2000 - io.HEADING_FULL
    d.follow = False
    d.run(50)
    assert d.out.rudder_order > 0
    assert d.out.setpoint > 62000


def test_override_passthrough_and_standby() -> None:
    d = Driver()
    d.run(2)
    out = d.tick(io.CMD_OVERRIDE_RUDDER, -1200)
    assert out.mode == io.MODE_OVERRIDE and out.rudder_order == -1200 and out.rudder_order_valid
    out = d.tick(io.CMD_OVERRIDE_RUDDER, 99999)
    assert out.rudder_order == d.cfg.rudder_max
    out = d.tick(io.CMD_STANDBY)
    assert out.mode == io.MODE_STANDBY and out.rudder_order_valid == 0


def test_rudder_limit_clamps_and_indicates() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    out = d.tick(io.CMD_SET_RUDDER_LIMIT, 500)
    assert out.rudder_limit == 500 and out.settings_dirty == 1
    d.follow = False
    d.heading = 10000
    d.tick()
    # a large error (90 deg) from a disturbed heading: order clamped, indicated
    d.heading = 10000 - 15708
    out = d.tick()
    assert out.rudder_order == 500
    assert out.rudder_limit_exceeded == 1
    out = d.tick(io.CMD_SET_RUDDER_LIMIT, 1)
    assert out.rudder_limit == io.RUDDER_LIMIT_MIN


def test_off_heading_alarm_after_delay_and_latch() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.follow = False
    d.heading = d.heading + 1800  # 10.3 deg off, above the default 10 deg
    for _ in range(100):  # 10 s: not yet
        out = d.tick()
        assert not out.alarms & io.ALARM_OFF_HEADING
        assert out.off_heading_exceeded == 1
    d.run(2)
    assert d.out.alarms & io.ALARM_OFF_HEADING
    assert d.out.alarms_unacked & io.ALARM_OFF_HEADING
    d.heading = d.heading - 1800
    out = d.tick()
    assert not out.alarms & io.ALARM_OFF_HEADING  # the condition went: rectified ...
    assert out.alarms_unacked & io.ALARM_OFF_HEADING  # ... and latched until acknowledged
    out = d.tick(io.CMD_ACK)
    assert not out.alarms & io.ALARM_OFF_HEADING and not out.alarms_unacked & io.ALARM_OFF_HEADING


def test_off_heading_limit_and_delay_configurable() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.tick(io.CMD_SET_OFF_HEADING_LIMIT, 500)
    out = d.tick(io.CMD_SET_OFF_HEADING_DELAY, 10)  # 1 s
    assert out.off_heading_limit == 500 and out.off_heading_delay == 10
    d.follow = False
    d.heading += 600
    d.run(12)
    assert d.out.alarms & io.ALARM_OFF_HEADING


def test_heading_lost_midships_and_frozen_integrator() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.follow = False
    d.heading += 300
    d.run(50)
    assert d.st.integ != 0
    d.send_heading = False
    d.run(10)  # 1 s: still ok
    assert not d.out.alarms & io.ALARM_HEADING_LOST
    out = d.tick()
    integ = d.st.integ
    assert out.alarms & io.ALARM_HEADING_LOST
    assert out.rudder_order == 0 and out.rudder_order_valid == 1
    assert out.status & io.STATUS_INTEGRATOR_FROZEN
    d.run(30)
    assert d.st.integ == integ
    d.send_heading = True
    out = d.tick()
    assert not out.status & io.STATUS_INTEGRATOR_FROZEN
    assert out.alarms_unacked & io.ALARM_HEADING_LOST  # latched
    assert not out.alarms & io.ALARM_HEADING_LOST  # the condition went: rectified, unacknowledged


def test_speed_log_lost_keeps_controller_and_warns() -> None:
    d = Driver()
    d.stw = 600  # point 0
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    assert d.out.controller == 0
    d.send_stw = False
    d.run(60)
    assert d.out.alarms & io.ALARM_SPEED_LOST
    assert d.out.controller == 0
    assert d.out.mode == io.MODE_AUTO


def test_steering_failure_when_rudder_does_not_follow() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.follow = False  # rudder stuck at 0
    d.tick(io.CMD_OVERRIDE_RUDDER, 3000)
    d.run(20)
    assert not d.out.alarms & io.ALARM_STEERING_FAILURE  # a slow gear would still be on its way
    d.run(60)
    assert d.out.alarms & io.ALARM_STEERING_FAILURE


def test_steering_ok_with_a_gear_at_nominal_rate() -> None:
    d = Driver()
    d.run(2)
    d.follow = False
    d.tick(io.CMD_OVERRIDE_RUDDER, 6000)
    for _ in range(300):
        d.rudder = min(6000, d.rudder + 44)  # 2.5 deg/s at 0.1 s
        d.tick()
        assert not d.out.alarms & io.ALARM_STEERING_FAILURE


def test_steering_failure_when_feedback_lost() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.send_rudder = False
    d.run(25)
    assert d.out.alarms & io.ALARM_STEERING_FAILURE


def test_task_overrun_alarm_latches() -> None:
    d = Driver()
    d.run(2)
    out = d.tick(overrun=1)
    assert out.alarms & io.ALARM_TASK_OVERRUN
    out = d.tick()
    assert not out.alarms & io.ALARM_TASK_OVERRUN and out.alarms_unacked & io.ALARM_TASK_OVERRUN
    out = d.tick(io.CMD_ACK)
    assert out.alarms == 0 and out.alarms_unacked == 0


def test_boot_alarm_from_settings() -> None:
    d = Driver(boot_alarms=io.ALARM_SETTINGS_CORRUPT)
    out = d.tick()
    assert out.alarms_unacked & io.ALARM_SETTINGS_CORRUPT  # raised at boot, no active condition
    assert not out.alarms & io.ALARM_SETTINGS_CORRUPT
    assert out.mode == io.MODE_STANDBY
    assert d.tick(io.CMD_ACK).alarms_unacked == 0


def test_heading_hold_converges_without_offset() -> None:
    d = Driver()
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.heading += 100
    d.follow = True
    out = d.tick()
    assert out.rudder_order < 0  # heading drifted to starboard: port rudder


def test_anti_windup_while_saturated() -> None:
    d = Driver()
    d.stw = 1300
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    d.follow = False
    sp = d.heading
    d.heading = sp - 6981  # 40 deg to port of the setpoint: the order saturates at the starboard limit
    for _ in range(3000):  # 5 minutes at the limit
        out = d.tick()
        assert out.rudder_order == out.rudder_limit
        assert out.rudder_limit_exceeded == 1
    lim_fine = d.st.rudder_limit << io.FINE_SHIFT
    assert abs(d.st.integ >> io.ISHIFT) < lim_fine // 10  # conditional integration: no wind-up
    d.heading = sp + 350  # now 2 deg to starboard: the order must turn to port at once
    d.tick()
    out = d.tick()
    assert out.rudder_order < 0
    assert out.rudder_limit_exceeded == 0
