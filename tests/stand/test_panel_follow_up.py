"""The bridge panel follows up its commands (bus/devices/panel.py, `follow_up`): a command that the
autopilot's status does not show within `CONFIRM_S` is sent again, at most `RESENDS` times, then given up
and said so; a command confirmed at once is sent once. The stand's fault bus loses the frames on purpose."""

from __future__ import annotations

import math

import pytest

from bus.devices.panel import CONFIRM_S, RESENDS
from stand import drive
from stand.rig import Stand, StandConfig
from stand.scenario import load, resolve

RAD = math.pi / 180.0
TS = 0.1


@pytest.fixture
def stand():
    s = Stand(StandConfig(plant="container", speed=7.0, heading=90 * RAD, lat=38.0, lon=5.0))
    try:
        s.panel.engage()
        s.tick()
        s.panel.set_heading(90 * RAD)  # exactly 90 deg (the engage takes the measured heading)
        s.run(1.0)
        assert s.panel.ext.get("mode") in (1, 2) and _hts_deg(s) == pytest.approx(90.0, abs=0.01)
        yield s
    finally:
        s.close()


def _hts_deg(s: Stand) -> float:
    hts = s.panel.status.get("heading_to_steer")
    assert hts is not None
    return hts / RAD


def _ticks(s: Stand, seconds: float) -> None:
    s.run(seconds)


def test_a_command_confirmed_at_once_is_sent_once(stand):
    p = stand.panel
    p.set_heading(100 * RAD)
    _ticks(stand, 5 * CONFIRM_S)
    assert _hts_deg(stand) == pytest.approx(100.0, abs=0.01)
    assert p.counters() == {"commands": 3, "resent": 0, "confirmed_after_resend": 0, "unconfirmed": 0,
                            "pending": 0}
    assert p.notes == []


def test_a_lost_heading_command_is_sent_again_and_lands(stand):
    p = stand.panel
    # the panel's frames all lost for one period: its 127237 (three frames) never reaches the autopilot
    stand.inject("bus", loss=1.0, target="panel", direction="tx")
    p.set_heading(120 * RAD)
    stand.tick()
    stand.clear("bus")
    assert stand.buses["panel"].counters["lost"] >= 3
    _ticks(stand, CONFIRM_S - 2 * TS)
    assert _hts_deg(stand) == pytest.approx(90.0, abs=0.5)  # not yet sent again
    assert p.resent == 0
    _ticks(stand, 1.0)
    assert _hts_deg(stand) == pytest.approx(120.0, abs=0.01)
    assert p.counters()["resent"] == 1 and p.counters()["confirmed_after_resend"] == 1
    assert p.counters()["pending"] == 0
    assert p.notes == [f"bridge panel: heading 120.0 deg not shown by the autopilot after {CONFIRM_S:g} s: "
                       f"sent again (2 of {RESENDS + 1})"]


def test_a_lost_engage_is_sent_again():
    s = Stand(StandConfig(plant="container", speed=7.0, heading=90 * RAD, lat=38.0, lon=5.0))
    try:
        s.inject("bus", loss=1.0, target="panel", direction="tx")
        s.panel.engage()
        s.tick()
        s.clear("bus")
        _ticks(s, 0.5)
        assert s.panel.ext.get("mode") == 0
        _ticks(s, CONFIRM_S)
        assert s.panel.ext.get("mode") in (1, 2) and s.panel.resent == 1  # AUTO or TURN
    finally:
        s.close()


def test_a_change_whose_confirmation_is_lost_is_sent_again_as_its_heading_not_as_a_second_change(stand):
    p = stand.panel
    # the command reaches the autopilot, its status frames do not (the autopilot's transmissions all lost)
    stand.inject("bus", loss=1.0, target="autopilot", direction="tx")
    p.change_heading(15 * RAD)
    _ticks(stand, CONFIRM_S + 3 * TS)
    stand.clear("bus")
    assert p.resent == 1
    _ticks(stand, 2.0)
    assert _hts_deg(stand) == pytest.approx(105.0, abs=0.01)  # not 120: a change sent twice turns twice
    assert p.counters()["pending"] == 0
    assert "change heading +15.0 deg (heading 105.0 deg)" in p.notes[0]


def test_a_command_never_confirmed_is_given_up_after_the_resends(stand):
    p = stand.panel
    stand.inject("bus", loss=1.0, target="panel", direction="tx")
    p.set_rudder_limit(8 * RAD)
    _ticks(stand, (RESENDS + 2) * CONFIRM_S + 0.5)
    assert stand.buses["panel"].counters["lost"] >= 3 * (RESENDS + 1)
    c = p.counters()
    assert c["resent"] == RESENDS and c["unconfirmed"] == 1 and c["pending"] == 0
    assert p.notes[-1] == ("bridge panel: rudder limit 8 deg not confirmed by the autopilot after "
                           f"{RESENDS + 1} sends: given up")
    n = len(p.notes)
    _ticks(stand, 3 * CONFIRM_S)
    assert len(p.notes) == n and p.resent == RESENDS  # given up: no more sends


def test_a_heading_in_standby_is_not_sent_again():
    s = Stand(StandConfig(plant="container", speed=7.0, heading=90 * RAD, lat=38.0, lon=5.0))
    try:
        s.run(0.5)
        s.panel.set_heading(120 * RAD)  # the autopilot takes headings in AUTO only
        _ticks(s, 3 * CONFIRM_S)
        assert s.panel.resent == 0 and s.panel.unconfirmed == 1
        assert s.panel.notes == ["bridge panel: heading 120.0 deg not taken: the autopilot is in STANDBY"]
    finally:
        s.close()


def test_one_resend_per_period_and_none_beside_a_press(stand):
    p = stand.panel
    stand.inject("bus", loss=1.0, target="panel", direction="tx")
    p.set_heading(120 * RAD)
    stand.tick()
    p.set_rudder_limit(8 * RAD)
    stand.tick()
    stand.clear("bus")
    _ticks(stand, CONFIRM_S - 2 * TS)
    assert p.resent == 0
    p.set_off_heading_limit(20 * RAD)  # a press in the period in which the heading is due: it waits a period
    stand.tick()
    assert p.resent == 0
    stand.tick()
    assert p.resent == 1
    stand.tick()
    assert p.resent == 2  # the rudder limit, one period later


def test_fault_bus_loss_steers_its_commanded_heading(tmp_path):
    """The shipped scenario's 120 deg command, given during the 20 % frame loss, is steered (it was lost
    before the panel followed its commands up); run to the end of the fault."""
    sc = load(resolve("fault-bus-loss"))
    sc.duration_s = 900.0
    m = drive.run(sc, tmp_path, drive.RunSetup(progress=False))
    assert [round(c["to_deg"], 1) for c in m["course_changes"]] == [120.0]
    assert m["stand_stats"]["autopilot"]["heading_to_steer"] == round(120 * RAD * 1e4)
    assert m["panel"]["resent"] >= 1 and m["panel"]["unconfirmed"] == 0
    assert any("sent again" in e["event"] for e in m["events"])
    rows = (tmp_path / "timeseries.csv").read_text().splitlines()
    head = rows[0].split(",")
    last = dict(zip(head, rows[-1].split(","), strict=True))
    assert abs(float(last["heading_deg"]) - 120.0) < 2.0
    assert "sent again" in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("tick_s, first_resend_at", [(None, 1.0), (0.1, 1.0), (0.5, 1.0), (1.0, 2.0),
                                                      (2.0, 4.0)])
def test_in_lockstep_a_command_waits_two_ticks_for_its_status(tick_s, first_resend_at):
    """A tick's status leaves after its answer, so in lockstep the status showing a command sent before tick
    k is certain to be in only with the answer of tick k+1: the follow-up waits at least two ticks (it sent
    the engage again at 1 s with 1 s ticks, where the status of the engage's tick is late by design)."""
    import can

    from bus.devices.panel import BridgePanel

    now = [0.0]
    bus = can.Bus(interface="virtual", channel="panel-follow-up-tick", receive_own_messages=False)
    try:
        p = BridgePanel(bus, lambda: now[0], 0x1234, tick_s=tick_s)
        p.engage()  # nobody answers: the status never shows it
        step = tick_s or 0.5
        while not p.follow_up():
            assert now[0] < 10.0
            now[0] = round(now[0] + step, 9)
        assert now[0] == pytest.approx(first_resend_at)
        assert p.resent == 1
    finally:
        bus.shutdown()
