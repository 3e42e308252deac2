"""`ship-plant run`'s timeline: `--event T:ACTION[=ARG]` and `--timeline FILE` parsing, errors, scheduling,
and the plant events applied to a plant (operator events end to end: tests/nodes/test_plant_timeline_run.py).
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import can
import pytest

from plant_emulator.cli import main as plant_main
from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.run_cli import EventPlayer, check_orders, check_times
from plant_emulator.timeline import TimelineError, collect, load_timeline, parse_event, schedule

# the event language (events/vocabulary.py): the scenario's names and units; the old `ship-plant run`
# spellings (heading-change, dropout=gyro,3, gear-stuck, ...) are still read, as the same events
_DROPOUT = {"fault": "dropout", "sensor": "gyro", "duration_s": 3.0}
_SLOW = {"fault": "gear_failure", "mode": "slow", "value": 0.5, "duration_s": 20.0}


def test_parse_every_action():
    cases = {
        "20:engage": ("engage", {}),
        "20.5:engage=90": ("engage", {"heading_deg": 90.0}),
        "21.5:standby": ("standby", {}),
        "600:ack": ("ack", {}),
        "40:heading=30": ("heading", {"heading_deg": 30.0}),
        "41:heading_change=-15": ("heading_change", {"delta_deg": -15.0}),
        "41:heading-change=-15": ("heading_change", {"delta_deg": -15.0}),
        "42:rudder_limit=20": ("rudder_limit", {"limit_deg": 20.0}),
        "42:rudder-limit=20": ("rudder_limit", {"limit_deg": 20.0}),
        "300:speed=9.0": ("speed", {"speed_m_s": 9.0}),
        "300:speed=speed_kn=10": ("speed", {"speed_m_s": 10 * 1852 / 3600}),
        "301:rpm=80": ("rpm", {"rpm": 80.0}),
        "500:fault=dropout,gyro,3": ("fault", _DROPOUT),
        "500:fault=dropout,sensor=gyro,duration_s=3": ("fault", _DROPOUT),
        "500:dropout=gyro,3": ("fault", _DROPOUT),
        "501:freeze=gyro": ("fault", {"fault": "freeze", "sensor": "gyro"}),
        "502:nan=log,2.5": ("fault", {"fault": "nan", "sensor": "log", "duration_s": 2.5}),
        "503:fault=spike,gyro,0.5,4": ("fault", {"fault": "spike", "sensor": "gyro", "magnitude": 0.5,
                                                 "count": 4}),
        "504:spike=rudder,-0.1": ("fault", {"fault": "spike", "sensor": "rudder", "magnitude": -0.1}),
        "505:fault=gear_failure": ("fault", {"fault": "gear_failure"}),
        "505:gear-stuck": ("fault", {"fault": "gear_failure", "mode": "stuck"}),
        "506:fault=gear_failure,stuck,,10": ("fault", {"fault": "gear_failure", "mode": "stuck",
                                                       "duration_s": 10.0}),
        "506:gear-stuck=10": ("fault", {"fault": "gear_failure", "mode": "stuck", "duration_s": 10.0}),
        "507:fault=gear_failure,slow,0.5,20": ("fault", _SLOW),
        "507:gear-slow=0.5,20": ("fault", _SLOW),
        "508:clear=gyro": ("clear", {"sensor": "gyro"}),
        "508:clear=dropout,gyro": ("clear", {"fault": "dropout", "sensor": "gyro"}),
        "509:clear=gear": ("clear", {"fault": "gear_failure"}),
        "510:clear=gear,slow": ("clear", {"fault": "gear_failure", "mode": "slow"}),
    }
    for text, (action, params) in cases.items():
        e = parse_event(text)
        assert e.action == action, text
        assert e.params == pytest.approx(params) if params else e.params == {}, text
        assert e.t == float(text.split(":")[0])
        assert e.operator == (action in ("engage", "standby", "ack", "heading", "heading_change",
                                         "rudder_limit"))


@pytest.mark.parametrize("text,fragment", [
    ("20:fault=loss,5", "fault 'loss' needs the stand"),
    ("20:fault=node_restart", "fault 'node_restart' needs the stand"),
    ("20:waypoint=38,5", "waypoint needs a stand's route"),
    ("20:clear=loss", "clear of 'loss' needs the stand"),
])
def test_stand_only_events_are_refused_by_ship_plant_run(text, fragment):
    """One language, two players: what only a stand can do is one line, not a crash in the run."""
    with pytest.raises(TimelineError, match=fragment):
        parse_event(text)


@pytest.mark.parametrize("text,fragment", [
    ("engage", "expected T:ACTION"),
    ("20:", "expected T:ACTION"),
    ("x:engage", "time 'x' is not a number"),
    ("nan:engage", "must be finite"),
    ("-1:engage", ">= 0"),
    ("20:fly", "unknown action 'fly'"),
    ("20:standby=now", "takes no argument"),
    ("20:engage=now", "heading_deg 'now' is not a number"),
    ("20:heading", "needs an argument"),
    ("20:heading=360", "heading_deg: must be < 360"),
    ("20:heading=north", "not a number"),
    ("20:heading_change=200", "delta_deg: must be <= 180"),
    ("20:heading-change=200", "delta_deg: must be <= 180"),
    ("20:rudder_limit=0", "limit_deg: must be >= 0.5"),
    ("20:rudder-limit=50", "limit_deg: must be <= 45"),
    ("20:speed=-3", "speed_m_s: must be >= 0"),
    ("20:speed=9,10", "at most 1 value (speed_m_s)"),
    ("20:speed=knots=3", "speed has no parameter 'knots'"),
    ("20:rpm=inf", "finite"),
    ("20:dropout=compass", "sensor: must be one of gyro, log, gnss, rudder (got 'compass')"),
    ("20:fault=sonar", "unknown fault 'sonar'"),
    ("20:fault=loss,percent=5,sensor=gyro", "sensor: not used by fault 'loss'"),
    ("20:dropout=gyro,0", "duration_s: must be > 0"),
    ("20:dropout=gyro,3,4", "at most 2 values (sensor, duration_s)"),
    ("20:spike=gyro", "magnitude: missing (required)"),
    ("20:spike=gyro,1,0", "count: must be >= 1"),
    ("20:spike=gyro,1,2.5", "count '2.5' must be a whole number"),
    ("20:gear-slow=1.5", "(0, 1]"),
    ("20:gear-stuck=1,2", "at most 1 value (duration_s)"),
    ("20:clear=gear,hardover", "mode: must be one of stuck, slow, offset"),
    ("20:clear=engine", "unknown target 'engine'"),
])
def test_bad_events_name_the_event(text, fragment):
    with pytest.raises(TimelineError) as exc:
        parse_event(text)
    msg = str(exc.value)
    assert msg.startswith(f"--event {text!r}"), msg
    assert fragment in msg, msg
    assert "\n" not in msg


def test_schedule_orders_by_time_with_automatic_clears_first():
    events = [parse_event(t, order=i) for i, t in enumerate(
        ["15:freeze=gyro", "10:dropout=gyro,5", "10:engage", "5:speed=9", "10:ack"])]
    out = schedule(events)
    assert [e.t for e in out] == [5, 10, 10, 10, 15, 15]
    assert [e.action for e in out] == ["speed", "fault", "engage", "ack", "clear", "fault"]
    clear = out[4]
    assert clear.derived and clear.params == {"sensor": "gyro"}
    # a gear failure with a duration clears only that failure
    g = schedule([parse_event("1:gear-slow=0.5,2"), parse_event("1:gear-stuck=4", order=1)])
    assert [(e.t, e.action, e.params.get("mode")) for e in g] == [
        (1, "fault", "slow"), (1, "fault", "stuck"), (3, "clear", "slow"), (5, "clear", "stuck")]
    # a spike with a period repeats until its duration is over, as in a stand scenario
    s = schedule([parse_event("10:fault=spike,sensor=gyro,magnitude=30,period_s=20,duration_s=60")])
    assert [(e.t, e.action, e.derived) for e in s] == [(10, "fault", False), (30, "fault", True),
                                                       (50, "fault", True)]


TIMELINE = """\
# the stand scenario
[[event]]
t = 2
action = "engage"

[[event]]
t = 5.0
action = "heading"
arg = 30

[[event]]
t = 405
action = "dropout"
arg = "gyro,3"
"""


def test_timeline_file_and_events_merge(tmp_path):
    f = tmp_path / "tl.toml"
    f.write_text(TIMELINE)
    evs = load_timeline(f)
    assert [(e.t, e.action) for e in evs] == [(2, "engage"), (5, "heading"), (405, "fault")]
    assert evs[1].params["heading_deg"] == 30
    assert evs[2].where == f"{f}:14"  # the line of its arg
    merged = collect(["5:speed=7.0", "1:standby"], str(f))
    assert [e.text for e in merged] == ["1:standby", "2:engage", "5:heading=30", "5:speed=7.0",
                                        "405:dropout=gyro,3", "408:clear=gyro (after 405:dropout=gyro,3)"]


@pytest.mark.parametrize("text,fragment", [
    ('[[event]]\nt = 1\naction = "engage"\n\n[[event]]\nt = 2\naction = "warp"\n',
     ":7: event[1].action: must be one of engage, standby"),
    ('[[event]]\nt = 1\n', ":1: event[0].action: missing (required)"),
    ('[[event]]\nt = "soon"\naction = "ack"\n', ":2: event[0].t: not a time"),
    ('[[event]]\nt = -4\naction = "ack"\n', ":2: event[0].t: must be >= 0"),
    ('[[event]]\nt = 1\naction = "ack"\nwhen = 3\n', ":4: event[0].when: unknown key"),
    ('[[event]]\nt = 1\naction = "heading"\narg = true\n', ":4: event[0].arg: must be a string or a number"),
    ('[[event]]\nt = 1\naction = "heading"\n\narg = 400\n', ":5: event[0].heading_deg: must be < 360"),
    ('[other]\nx = 1\n[[event]]\nt = 1\naction = "heading"\n', ":1: other: unknown key (allowed: event)"),
    ('speed = 3\n', ":1: speed: unknown key"),
    ('[[event]\nt = 1\n', "not valid TOML"),
])
def test_bad_timeline_files_name_the_line(tmp_path, text, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(TimelineError) as exc:
        load_timeline(f)
    msg = str(exc.value)
    assert msg.startswith(str(f)), msg
    assert fragment in msg, msg


def test_missing_timeline_file(tmp_path):
    with pytest.raises(TimelineError, match="--timeline .*nope.toml"):
        load_timeline(tmp_path / "nope.toml")


def test_times_and_orders_checked_against_the_run():
    evs = schedule([parse_event("59.9:ack"), parse_event("59:dropout=gyro,10", order=1)])
    check_times(evs, 60.0, 0.1)  # the automatic clear may fall after the end
    with pytest.raises(TimelineError, match=r"after the run's last tick \(59.5 s; --duration 60\)"):
        check_times([parse_event("59.9:ack")], 60.0, 0.5)
    plant = Plant(PlantConfig(model="paper"))
    check_orders([parse_event("1:speed=7.0"), parse_event("2:rpm=80")], plant)
    with pytest.raises(TimelineError, match="'3:speed=0.3': speed_order 0.3"):
        check_orders([parse_event("3:speed=0.3")], plant)
    with pytest.raises(TimelineError, match="'3:rpm=180': rpm_order"):
        check_orders([parse_event("3:rpm=180")], plant)


@pytest.mark.parametrize("argv,fragment", [
    (["--event", "20:fly"], "unknown action 'fly'"),
    (["--event", "999:ack"], "after the run's last tick"),
    (["--event", "2:speed=0.3"], "speed_order 0.3"),
    (["--timeline", "/nonexistent/tl.toml"], "--timeline /nonexistent/tl.toml"),
])
def test_cli_bad_events_exit_2_one_line(argv, fragment, capsys):
    rc = plant_main(["run", "--can", "virtual:tl-bad", "--nmea", "none", "--model", "paper",
                     "--clock", "lockstep", "--wait-autopilot", "0.1", *argv])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1, err


def test_player_applies_plant_events_at_their_tick():
    plant = Plant(PlantConfig(model="paper", seed=1))
    node = SimpleNamespace(plant=plant, pending_speed=None, pending_rpm=None)
    evs = collect(["0.2:speed=7.0", "0.2:dropout=gyro,0.3", "0.4:gear-slow=0.5", "0.4:rpm=70",
                   "0.6:spike=log,1.0,2", "0.7:gear-stuck", "0.9:clear=gear"], None)
    player = EventPlayer(evs, node)
    seen = []
    for k in range(10):
        t = round(k * 0.1, 9)
        player.apply_due(t)
        seen.append((t, plant.sensors["gyro"].failure, plant.gear.rate_factor, plant.gear.stuck,
                     node.pending_speed, node.pending_rpm))
        node.pending_speed = node.pending_rpm = None  # as PlantNode.advance() takes them
    assert [s[1] for s in seen] == [None, None, "dropout", "dropout", "dropout", None, None, None, None, None]
    assert [s[2] for s in seen] == [1.0] * 4 + [0.5] * 5 + [1.0]
    assert [s[3] for s in seen] == [False] * 7 + [True] * 2 + [False]
    assert seen[2][4] == 7.0 and seen[4][5] == 70.0 and seen[4][4] is None
    assert plant.sensors["log"]._spike_count == 2 and plant.sensors["log"].failure == "spike"
    assert len(player.applied) == 8 and player.commands == 0
    assert player.applied[0] == {"t": 0.2, "event": "0.2:speed=7.0"}


def test_realtime_run_drops_the_gyro_frames_of_a_dropout(capsys):
    """In-process `ship-plant run` on a virtual bus: no gyro readings for exactly the dropout's ticks.

    The gyro's SID counts its readings (10 Hz, one per 0.1 s step) whether or not a frame could go out yet
    (the first steps may fall in the address-claim window), so the last SID tells how many readings there
    were: 20 steps, 4 of them (1.0, 1.1, 1.2, 1.3 s) without one."""
    with can.Bus(interface="virtual", channel="tl-rt", receive_own_messages=False) as bus:
        rc = plant_main(["run", "--can", "virtual:tl-rt", "--nmea", "none", "--model", "paper", "--clock",
                         "realtime", "--heading-from", "n2k", "--speed-from", "n2k", "--duration", "2.0",
                         "--event", "1.0:dropout=gyro,0.4", "--no-autopilot", "--json"])
        assert rc == 0
        summary = json.loads(capsys.readouterr().out)
        sids = []
        while (msg := bus.recv(0.0)) is not None:
            if (msg.arbitration_id >> 8) & 0x3FFFF == 127250:
                sids.append(msg.data[0])
    assert summary["ticks"] == 20
    assert summary["events"]["applied"] == 2 and summary["events"]["given"] == 1
    assert [e["t"] for e in summary["events"]["log"]] == [pytest.approx(1.0), pytest.approx(1.4)]
    assert sids and sids == list(range(sids[0], 16)), sids  # 16 readings, in order, none lost once claimed
    assert sids[0] <= 10  # the readings after the dropout (SIDs 10..15) all went out
    assert "panel" not in summary  # no operator events: no panel node


def test_timeline_file_takes_the_scenario_keys(tmp_path):
    """A timeline file holds the same [[event]] tables as a stand scenario (one language)."""
    f = tmp_path / "tl.toml"
    f.write_text('[[event]]\nt = 5\naction = "heading_change"\ndelta_deg = -10\n\n'
                 '[[event]]\nt = 6\naction = "fault"\nfault = "dropout"\nsensor = "gyro"\nduration_s = 2\n\n'
                 '[[event]]\nt = 7\naction = "fault"\nfault = "dropout"\nsensor = "sonar"\n')
    with pytest.raises(TimelineError, match=r"tl.toml:17: event\[2\].sensor: must be one of gyro"):
        load_timeline(f)
    f.write_text(f.read_text().rsplit("[[event]]", 1)[0])
    evs = load_timeline(f)
    assert [(e.t, e.action, e.params) for e in evs] == [
        (5.0, "heading_change", {"delta_deg": -10}),
        (6.0, "fault", {"fault": "dropout", "sensor": "gyro", "duration_s": 2})]
    assert evs[1].where == f"{f}:7" and evs[1].text == "6:fault=dropout,sensor=gyro,duration_s=2"
    assert parse_event(evs[1].text).params == pytest.approx(evs[1].params)  # the text parses back
