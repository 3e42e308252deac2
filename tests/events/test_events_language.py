"""The one event language (events/): a stand scenario's [[event]] tables, `ship-plant run --event` and its
`--timeline` file are one vocabulary, read by one parser (issue 13 item 3, issue 14 item 11)."""

from __future__ import annotations

from pathlib import Path

import pytest

from events import parse as P
from events import vocabulary as V
from plant_emulator import timeline
from stand import scenario

ROOT = Path(__file__).resolve().parents[2]


def _toml_event(body: str):
    sc = scenario.loads(f"duration_s = 1000\n\n[[event]]\n{body}\n", "x.toml")
    return sc.events[0]


@pytest.mark.parametrize("toml,cli", [
    ('t = 41\naction = "heading_change"\ndelta_deg = -15', "41:heading_change=-15"),
    ('t = 42\naction = "rudder_limit"\nlimit_deg = 20', "42:rudder_limit=20"),
    ('t = 40\naction = "heading"\nheading_deg = 30', "40:heading=30"),
    ('t = 500\naction = "fault"\nfault = "dropout"\nsensor = "gyro"\nduration_s = 3',
     "500:fault=dropout,gyro,3"),
    ('t = 500\naction = "fault"\nfault = "spike"\nsensor = "gyro"\nmagnitude = 30\ncount = 2',
     "500:fault=spike,gyro,30,2"),
    ('t = 505\naction = "fault"\nfault = "gear_failure"\nmode = "slow"\nvalue = 0.5',
     "505:fault=gear_failure,slow,0.5"),
    ('t = 300\naction = "speed"\nspeed_kn = 10', "300:speed=speed_kn=10"),
    ('t = 600\naction = "clear"\nsensor = "gyro"', "600:clear=gyro"),
])
def test_one_event_one_meaning_in_a_scenario_and_on_the_command_line(toml, cli):
    a, b = _toml_event(toml), timeline.parse_event(cli)
    assert (a.t, a.action) == (b.t, b.action)
    assert a.params == pytest.approx(b.params)


def test_the_command_line_spells_actions_as_the_scenario_does():
    """Issue 14 item 11: `heading_change` in TOML was `heading-change` on the command line; now one spelling
    (the old hyphens are still read, as the same action)."""
    assert timeline.parse_event("41:heading_change=-15").action == "heading_change"
    assert timeline.parse_event("41:heading-change=-15").action == "heading_change"
    assert timeline.parse_event("42:rudder_limit=20").action == "rudder_limit"
    assert set(timeline.ACTIONS) <= set(V.ACTIONS) == set(scenario.ACTIONS)


def test_one_reader_and_one_line_finder_for_both():
    assert scenario.key_lines is P.key_lines and scenario.parse_time is P.parse_time
    assert scenario.Event is timeline.Event is P.Event
    assert not hasattr(timeline, "_event_lines")  # the second regex line finder is gone


def test_a_scenario_error_names_file_line_and_key_as_before():
    with pytest.raises(scenario.ScenarioError, match=r"x.toml:7: event\[0\].sensor: must be one of"):
        _toml_event('t = 1\naction = "fault"\nfault = "dropout"\nsensor = "sonar"')
    with pytest.raises(scenario.ScenarioError, match=r"x.toml:7: event\[0\].mode: must be one of stuck"):
        _toml_event('t = 1\naction = "fault"\nfault = "gear_failure"\nmode = "hardover"')  # no such gear mode


def test_the_tables_agree_with_their_owners():
    from plant_emulator.plant import Plant, PlantConfig
    from plant_emulator.steering_gear import FAILURES
    from stand.rig import SENSOR_FAULTS as STAND_SENSORS

    assert set(V.GEAR_MODES) == set(FAILURES)
    assert set(V.SENSORS) == set(STAND_SENSORS) == set(Plant(PlantConfig(model="paper")).sensors)
    assert set(V.SPIKE_UNITS) == set(V.SENSORS)
    assert set(V.FAULT_PARAMS) == set(V.FAULTS) == set(V.FAULT_REQUIRED)
    for fault, names in V.FAULT_PARAMS.items():
        assert set(V.FAULT_REQUIRED[fault]) <= set(names)
        assert all(V.ACTIONS["fault"].param(n) for n in names)


def test_docs_hold_the_table():
    text = (ROOT / "docs" / "events.md").read_text()
    assert V.table_markdown() in text, "docs/events.md: paste events.vocabulary.table_markdown()"


def test_spike_units_are_the_scenarios_degrees_on_both():
    import math

    from stand.dispatch import fault_call

    assert V.spike_si("gyro", 30) == {"heading": pytest.approx(math.radians(30))}
    assert fault_call("spike", {"sensor": "gyro", "magnitude": 30, "count": 3}) == (
        "gyro", {"mode": "spike", "magnitude": V.spike_si("gyro", 30), "count": 3})


def test_ship_plant_run_help_speaks_the_one_language(capsys):
    """`ship-plant run --help` listed heading-change, rudder-limit, gear-stuck: the old spellings."""
    from plant_emulator.cli import main as plant_main

    with pytest.raises(SystemExit) as exc:
        plant_main(["run", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "heading_change" in text and "rudder_limit" in text and "fault=dropout,gyro,3" in text
    assert "heading-change" not in text and "gear-stuck" not in text and "rudder-limit" not in text
