"""The run loop's parts (issue 13 item 5): the event dispatcher, the officer of the watch, the leg metrics."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from stand_fakes import FakeStand

from stand import metrics as M
from stand import route as R
from stand.dispatch import EventDispatcher, clear_kind
from stand.scenario import ScenarioError, loads
from stand.watch import ENGAGE_TRIES, NAV_EVERY_S, WatchOfficer

Note = tuple[float, str]


def _officer(stand: FakeStand, nav: R.Navigator | None = None) -> tuple[WatchOfficer, list[Note]]:
    notes: list[tuple[float, str]] = []
    officer = WatchOfficer(stand, lambda what: notes.append((stand.sim_time, what)), nav)
    officer.last = stand.snapshot()
    return officer, notes


def _period(stand: FakeStand, officer: WatchOfficer, dispatcher: EventDispatcher | None = None) -> None:
    """One control period as the run loop does it."""
    t = stand.sim_time
    if dispatcher is not None:
        dispatcher.due(t)
    officer.navigate(t)
    officer.press_next()
    officer.check_engage(t)
    stand.tick()
    officer.last = stand.snapshot()


def test_the_officer_presses_one_button_per_period():
    stand = FakeStand()
    officer, notes = _officer(stand)
    officer.order("engage", None, "engage (AUTO)")
    officer.order("set_heading", 30.0, "preset heading 30 deg")
    officer.order("change_heading", -10.0, "change heading -10 deg")
    for _ in range(3):
        _period(stand, officer)
    assert [s[0] for s in stand.panel.sent] == ["engage", "set_heading", "change_heading"]
    assert stand.panel.sent[2][1] == pytest.approx(math.radians(-10))
    assert stand.hts == pytest.approx(math.radians(20))
    assert [n[1] for n in notes] == ["engage (AUTO)", "preset heading 30 deg", "change heading -10 deg"]


def test_a_refused_engage_is_pressed_again_then_given_up():
    stand = FakeStand()
    stand.faults["dropout"] = {}  # no heading: the fake autopilot refuses to engage
    officer, notes = _officer(stand)
    officer.order("engage", None, "engage (AUTO)")
    for _ in range(100):  # 10 s
        _period(stand, officer)
    presses = [s for s in stand.panel.sent if s[0] == "engage"]
    assert len(presses) == ENGAGE_TRIES
    assert [n[1] for n in notes].count("engage again (not engaged after 2 s)") == ENGAGE_TRIES - 1
    assert notes[-1][1] == "engage refused 3 times: left in standby"
    # a retry is queued 2 s after the last press and pressed in the next period; given up 2 s after the third
    t = [n[0] for n in notes]
    assert t[0] == 0.0 and all(2.0 <= b - a <= 2.25 for a, b in zip(t, t[1:], strict=False)), t


def test_the_officer_sends_a_heading_again_that_did_not_take():
    wps = [R.Waypoint("A", 38.0, 5.0, port=True), R.Waypoint("B", 38.2, 5.0, port=True)]
    nav = R.Navigator(wps, arrival_radius_m=200.0)
    stand = FakeStand(lat=38.0, lon=5.0, heading=math.radians(10.0))
    officer, notes = _officer(stand, nav)
    officer.order("engage", None, "engage (AUTO)")
    for _ in range(int(2 * NAV_EVERY_S / stand.ts) + 2):
        _period(stand, officer)
        stand.hts = math.radians(10.0)  # the autopilot keeps its own heading: the order does not take
    assert nav.heading == pytest.approx(0.0, abs=0.5)
    texts = [n[1] for n in notes]
    assert any(t.startswith("navigator: ") and "heading" in t for t in texts), texts
    assert any(t.endswith("deg (again)") for t in texts), texts


SCENARIO = """
duration_s = 100
[[event]]
t = 1
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 2
[[event]]
t = 1
action = "fault"
fault = "spike"
sensor = "rudder"
magnitude = 3
period_s = 1
duration_s = 3
[[event]]
t = 5
action = "fault"
fault = "node_restart"
[[event]]
t = 6
action = "clear"
fault = "gear_failure"
[[event]]
t = 7
action = "heading_change"
delta_deg = 15
"""


def test_the_dispatcher_plays_faults_clears_and_repeats():
    sc = loads(SCENARIO, "d.toml")
    stand = FakeStand()
    officer, notes = _officer(stand)
    dispatcher = EventDispatcher(stand, officer, sc.events, sc.source)
    for _ in range(80):
        _period(stand, officer, dispatcher)
    assert [k for k, _ in stand.injected] == ["gyro", "rudder", "rudder", "rudder"]
    assert stand.injected[1][1] == {"mode": "spike", "magnitude": {"angle": pytest.approx(math.radians(3))}}
    assert stand.cleared == ["gyro", "gear"]
    assert stand.restarts == ["autopilot"]
    times = {n[1]: round(n[0], 1) for n in notes}
    assert times["clear gyro"] == 3.0 and times["clear gear"] == 6.0
    assert ("change_heading", pytest.approx(math.radians(15))) in stand.panel.sent
    assert clear_kind({"sensor": "log"}) == "log" and clear_kind({"fault": "loss"}) == "bus"


def test_nav_settings_events_reach_the_panel():
    """Issue 19: the scenario actions xte_limit and lookahead (65301 commands 4 / 5, or $PSSTN)."""
    sc = loads('duration_s = 10\n[[event]]\nt = 1\naction = "xte_limit"\nxte_limit_m = 150\n'
               '[[event]]\nt = 2\naction = "lookahead"\nlookahead_m = 0\n'
               '[[event]]\nt = 3\naction = "lookahead"\nlookahead_m = 800\n', "n.toml")
    stand = FakeStand()
    officer, notes = _officer(stand)
    dispatcher = EventDispatcher(stand, officer, sc.events, sc.source)
    for _ in range(40):
        _period(stand, officer, dispatcher)
    assert [s for s in stand.panel.sent if s[0].startswith("set_")] == [
        ("set_xte_limit", 150.0), ("set_lookahead", 0.0), ("set_lookahead", 800.0)]
    assert "lookahead automatic" in [n[1] for n in notes]
    bad = loads('duration_s = 10\n[[event]]\nt = 1\naction = "lookahead"\nlookahead_m = 5\n', "b.toml")
    d2 = EventDispatcher(stand, officer, bad.events, bad.source)
    with pytest.raises(ScenarioError, match="b.toml:3: lookahead_m 5"):
        d2.due(1.0)


def test_a_waypoint_without_a_route_names_its_line():
    sc = loads('duration_s = 10\n[[event]]\nt = 1\naction = "waypoint"\nlat = 38\nlon = 5\n', "w.toml")
    stand = FakeStand()
    officer, _ = _officer(stand)
    dispatcher = EventDispatcher(stand, officer, sc.events, sc.source)
    with pytest.raises(ScenarioError, match="w.toml:3: a waypoint event needs a route"):
        dispatcher.due(1.0)


def test_leg_details_in_metrics():
    wps = [R.Waypoint("A", 38.0, 5.0, port=True), R.Waypoint("B", 38.5, 5.0, port=True),
           R.Waypoint("C", 38.5, 5.5, port=True)]
    metrics = {"legs": [{}, {}], "course_changes": [{"t_s": 10.0, "overshoot_deg": 1.5},
                                                    {"t_s": 20.0, "overshoot_deg": 0.5},
                                                    {"t_s": 150.0, "overshoot_deg": 2.0}]}
    legs = [{"t_start": 0.0, "t_end": 100.0}, {"t_start": 100.0, "t_end": None}]
    M.leg_details(metrics, legs, wps, [55_000.0, 44_000.0], {0: 0.2}, [(50.0, 1, 2), (120.0, 2, 1),
                                                                         (130.0, 1, 2)])
    a, b = metrics["legs"]
    assert a["initial_bearing_deg"] == 0.2 and b["initial_bearing_deg"] is None
    assert a["port_bearing_deg"] == pytest.approx(0.0, abs=0.01)
    assert b["port_bearing_deg"] == pytest.approx(90.0, abs=0.3)
    assert (a["planned_km"], b["planned_km"]) == (55.0, 44.0)
    assert (a["course_changes"], a["max_overshoot_deg"], a["switches"]) == (2, 1.5, 1)
    assert (b["course_changes"], b["max_overshoot_deg"], b["switches"]) == (1, 2.0, 2)


def test_the_run_loop_reads_no_private_state_and_guesses_no_api():
    """Issue 13 item 5: no `getattr(stand, ...)` duck typing, no `nav._heading` read in the loop."""
    root = Path(__file__).resolve().parents[2] / "stand"
    for name in ("drive.py", "watch.py", "dispatch.py"):
        text = (root / name).read_text()
        assert "getattr(stand" not in text and "hasattr(panel" not in text, name
        assert "._heading" not in text, name


@pytest.mark.parametrize("turn_radius_m", [None, 600.0], ids=["arrival-circle", "wheel-over"])
def test_the_navigator_re_aims_only_once_the_ship_has_steadied(turn_radius_m):
    """crosslaw: the navigator re-aimed at its waypoint every degree the bearing drifted, also while the ship
    still turned onto the new course (on the short crossing 24-35 orders in the turn at La Spezia, and a 1
    deg re-aim at the end of the paper setting's 41.8 deg turn that the fast plant overshot): each re-aim a
    new target mid-manoeuvre. Now a re-aim waits until the ship has kept within STEADY_DEG of the heading to
    steer for STEADY_S; with a planned wheel-over the arrival orders the next segment's course."""
    from stand import watch as W

    a = R.Waypoint("A", 38.0, 5.0, port=True)
    b = R.Waypoint("B", *R.direct(a.lat, a.lon, 0.0, 6000.0))
    c = R.Waypoint("C", *R.direct(b.lat, b.lon, 100.0, 9000.0), port=True)
    nav = R.Navigator([a, b, c], arrival_radius_m=200.0, turn_radius_m=turn_radius_m)
    stand = FakeStand(lat=a.lat, lon=a.lon, heading=0.0)
    officer, notes = _officer(stand, nav)
    officer.order("engage", None, "engage (AUTO)")
    err: list[tuple[float, float]] = []
    while not nav.done and stand.sim_time < 3000.0:
        _period(stand, officer)
        err.append((stand.sim_time, abs(M.wrap180(math.degrees(stand.heading - stand.hts)))))
    assert nav.done
    orders = [(t, text) for t, text in notes if text.startswith("navigator:") and "heading" in text]
    arrivals = [t for t, text in orders if "arrived at B" in text]
    assert len(arrivals) == 1
    reaims = [t for t, text in orders if "course to" in text and t > arrivals[0]]
    assert reaims, orders  # the ship ends the turn off the track: the navigator corrects it
    steady_s, steady_deg = getattr(W, "STEADY_S", 60.0), getattr(W, "STEADY_DEG", 1.0)
    for t in reaims:
        before = [e for te, e in err if t - steady_s <= te < t]
        assert max(before) <= steady_deg + 0.3, (t, max(before), orders)  # main: 95-99 deg (in the turn)
    if turn_radius_m is not None:
        turn = next(text for t, text in orders if "arrived at B" in text)
        course = round(R.inverse(b.lat, b.lon, c.lat, c.lon)[1], 1)
        assert f"heading {course:.1f} deg" in turn, turn  # the segment's course, once
