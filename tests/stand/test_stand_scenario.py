"""Scenario files: good files load, bad files fail with the key and its line."""

from __future__ import annotations

import re

import pytest

from stand import scenario as sc
from stand.scenario import ScenarioError, key_lines, loads, parse_time

GOOD = """\
name = "steps"
duration_s = 600
seed = 7

[plant]
model = "container"
steering = "mss"

[autopilot]
bank = "linearized"
beta = 40

[bus]
wiring = "n0183"
can = "virtual:x"

[clock]
mode = "lockstep"
ts = 0.1

[sea]
state = 4
current_kn = 1.0
current_dir_deg = 90

[[event]]
t = 0
action = "engage"

[[event]]
t = "00:01:00"
action = "heading"
heading_deg = 30

[[event]]
t = 120
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 30

[[event]]
t = 300
action = "speed"
speed_kn = 10
"""


def test_good_file_loads():
    s = loads(GOOD, "steps.toml")
    assert s.name == "steps" and s.duration_s == 600 and s.seed == 7
    assert s.plant == "container" and s.bank == "linearized" and s.beta == 40
    assert s.sea_state == 4 and abs(s.current_m_s - 0.5144) < 1e-3
    assert [e.action for e in s.events] == ["engage", "heading", "fault", "speed"]
    assert s.events[1].t == 60.0
    assert abs(s.events[3].params["speed_m_s"] - 10 * 1852 / 3600) < 1e-9
    assert s.events[2].line == 36  # the line of its t key


def test_key_lines_finds_tables_arrays_and_dotted_keys():
    text = 'a = 1\n[plant]\nmodel = "x"\n[[event]]\nt = 1\n[[event]]\nt = 2\nsea.state = 3\n'
    lines = key_lines(text)
    assert lines[("a",)] == 1
    assert lines[("plant", "model")] == 3
    assert lines[("event", 0, "t")] == 5
    assert lines[("event", 1, "t")] == 7
    assert lines[("event", 1, "sea", "state")] == 8


def test_key_lines_skips_multiline_arrays():
    text = "x = [\n  1,\n  2,\n]\ny = 3\n"
    assert key_lines(text) == {("x",): 1, ("y",): 5}


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        (
            'model = "container"',
            'model = "tanker"',
            "steps.toml:6: plant.model: must be one of container, paper",
        ),
        ("state = 4", "state = 12", "steps.toml:22: sea.state:"),
        ("beta = 40", 'beta = "big"', "steps.toml:11: autopilot.beta: must be a number"),
        ('steering = "mss"', 'steering = "mss"\ncolour = "red"', "steps.toml:8: plant.colour: unknown key"),
        ('sensor = "gyro"', 'sensor = "sonar"', "steps.toml:39: event[2].sensor: must be one of"),
        ('action = "engage"', 'action = "dance"', "steps.toml:28: event[0].action: must be one of"),
        ('t = "00:01:00"', 't = "soon"', "steps.toml:31: event[1].t: not a time"),
        ("heading_deg = 30", "heading_deg = 400", "steps.toml:33: event[1].heading_deg: must be < 360"),
        (
            "speed_kn = 10",
            "speed_kn = 10\nspeed_m_s = 3",
            "steps.toml:46: event[3].speed_m_s: give exactly one",
        ),
        ("duration_s = 30", "duration_s = 30\npercent = 5", "steps.toml:41: event[2].percent: not used by"),
        ("t = 300", "t = 900", "steps.toml:43: event t=900 s is after the end"),
        ("seed = 7", "seed = -1", "steps.toml:3: seed: must be a non-negative integer"),
        ('mode = "lockstep"', 'mode = "sometimes"', "steps.toml:18: clock.mode:"),
    ],
)
def test_bad_files_name_key_and_line(old, new, needle):
    assert old in GOOD
    with pytest.raises(ScenarioError) as exc:
        loads(GOOD.replace(old, new, 1), "steps.toml")
    assert needle in str(exc.value)


def test_missing_required_keys():
    with pytest.raises(ScenarioError, match=r"x.toml:1: duration_s: missing"):
        loads('name = "x"\n', "x.toml")
    with pytest.raises(ScenarioError, match=r"x.toml:2: event\[0\].t: missing"):
        loads('duration_s = 10\n[[event]]\naction = "ack"\n', "x.toml")
    with pytest.raises(ScenarioError, match=r"x.toml:2: event\[0\].percent: missing"):
        loads('duration_s = 10\n[[event]]\nt = 1\naction = "fault"\nfault = "loss"\n', "x.toml")


def test_toml_syntax_error_has_line():
    with pytest.raises(ScenarioError, match=r"x.toml:2: not valid TOML"):
        loads("duration_s = 10\nplant = [\n", "x.toml")


def test_scenario_error_is_a_usage_error():
    from bus.cli_common import UsageError

    assert issubclass(ScenarioError, UsageError)


def test_parse_time_forms():
    assert parse_time(5) == 5.0
    assert parse_time("01:02:03") == 3723.0
    assert parse_time("1h30m") == 5400.0
    assert parse_time("90s") == 90.0
    assert parse_time("2.5h") == 9000.0
    with pytest.raises(ValueError):
        parse_time("later")


def test_route_without_duration_is_fine():
    s = loads('[route]\nname = "crossing"\n', "c.toml")
    assert s.duration_s is None and s.has_route


def test_waypoints_validation():
    s = loads("duration_s = 10\n[route]\nwaypoints = [[40.0, 3.0], {lat = 41.0, lon = 3.5, speed_kn = 12}]\n")
    assert s.waypoints[1]["speed_m_s"] == pytest.approx(12 * 1852 / 3600)
    with pytest.raises(ScenarioError, match=r":3: route.waypoints: entry 0: lat must be"):
        loads("duration_s = 10\n[route]\nwaypoints = [[140.0, 3.0]]\n")


def test_dumps_round_trip():
    s = loads(GOOD, "steps.toml")
    again = loads(sc.dumps(s), "again.toml")
    for key in ("name", "duration_s", "seed", "plant", "bank", "beta", "sea_state", "current_m_s", "clock"):
        assert (
            getattr(again, key) == pytest.approx(getattr(s, key))
            if isinstance(getattr(s, key), float)
            else getattr(again, key) == getattr(s, key)
        )
    assert [(e.t, e.action, e.params) for e in again.events] == [(e.t, e.action, e.params) for e in s.events]


def test_every_shipped_scenario_loads():
    files = sc.shipped()
    assert len(files) >= 8
    for f in files:
        s = sc.load(f)
        assert s.duration_s or s.has_route


def test_banks_and_switching():
    s = loads('duration_s = 10\n[autopilot]\nbank = "fixed-unom"\nswitching = "plain"\n')
    assert s.bank.endswith("stand/banks/fixed-unom.toml") and s.switching == "plain"
    with pytest.raises(ScenarioError, match=r"x.toml:3: autopilot.bank: unknown bank 'nope'"):
        loads('duration_s = 10\n[autopilot]\nbank = "nope"\n', "x.toml")
    with pytest.raises(
        ScenarioError, match=r"x.toml:3: autopilot.switching: must be one of plain, hysteresis"
    ):
        loads('duration_s = 10\n[autopilot]\nswitching = "fuzzy"\n', "x.toml")


def test_route_leg():
    assert loads('[route]\nname = "crossing"\nleg = 2\n').leg == 2
    with pytest.raises(ScenarioError, match=r"x.toml:3: route.leg: must be 1, 2 or 3"):
        loads('[route]\nname = "crossing"\nleg = 5\n', "x.toml")


def test_minutes_seconds_are_unambiguous():
    assert parse_time("25:00") == 1500.0  # MM:SS: 25 minutes (docs/stand.md)
    assert parse_time("1:25:00") == 5100.0
    for bad in ("1:75", "00:61:00", "1:-5", "::", "1:2:3:4", "1: "):
        with pytest.raises(ValueError):
            parse_time(bad)  # today "1:75" is 135 s and "00:61:00" is 61 min


EV = "duration_s = 60\n[[event]]\nt = 0\n"


@pytest.mark.parametrize(
    "text, key",
    [
        (EV + 'action = "heading"\nheading_deg = 360\n', "event[0].heading_deg"),
        (EV + 'action = "engage"\nheading_deg = 360e0\n', "event[0].heading_deg"),
        ("duration_s = 60\n[initial]\nheading_deg = 360\n", "initial.heading_deg"),
        ("duration_s = 60\n[sea]\ncurrent_dir_deg = 360\n", "sea.current_dir_deg"),
    ],
)
def test_an_angle_of_360_is_refused(text, key):
    with pytest.raises(ScenarioError, match=re.escape(f"{key}: must be < 360")):
        loads(text, "x.toml")
    loads(text.replace("360", "359.9"), "x.toml")


def test_repeated_change_heading_presses():
    s = loads(
        'duration_s = 100\n[[event]]\nt = 10\naction = "heading_change"\ndelta_deg = 90\npresses = 3\n'
        "interval_s = 8\n",
        "x.toml",
    )
    assert [(e.t, e.action, e.params) for e in s.events] == [
        (t, "heading_change", {"delta_deg": 90}) for t in (10.0, 18.0, 26.0)
    ]
    assert [e.t for e in loads(sc.dumps(s), "again.toml").events] == [10.0, 18.0, 26.0]
    with pytest.raises(ScenarioError, match=r"event\[0\].presses: must be >= 1"):
        loads('duration_s = 100\n[[event]]\nt = 1\naction = "heading_change"\ndelta_deg = 9\npresses = 0\n')
    with pytest.raises(ScenarioError, match="after the end of the run"):
        loads('duration_s = 12\n[[event]]\nt = 10\naction = "heading_change"\ndelta_deg = 9\npresses = 3\n')
