"""The autopilot's weather setting on the stand: `[autopilot] weather`, `--weather` on `stand run` and
`stand crossing`, a campaign's `weather` override; carried by the settings file, recorded in metrics.json."""

from __future__ import annotations

import json

import pytest

from firmware.settings import FileEeprom, SettingsStore
from stand import cli, drive
from stand.campaign import spec as C
from stand.scenario import ScenarioError, dumps, loads

SEA = """
name = "weather"
duration_s = 180
seed = 3
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 7.0
[sea]
state = 5
[[event]]
t = 0
action = "engage"
heading_deg = 90
"""


def test_weather_key_values_and_settings():
    # the default is auto since seaway (issue 12's realistic sea; it was off)
    assert loads("duration_s = 1\n").weather == "auto"
    assert drive.autopilot_settings(loads("duration_s = 1\n")).weather == 8
    for value, name, setting in (('"off"', "off", 0), ("3", "3", 3), ("7", "7", 7), ('"auto"', "auto", 8)):
        sc = loads(f"duration_s = 1\n[autopilot]\nweather = {value}\n")
        assert sc.weather == name
        assert drive.autopilot_settings(sc).weather == setting
        # the scenario as run keeps it (only when not the default, auto) and reads back the same
        text = dumps(sc)
        assert ("weather" in text) == (name != "auto")
        assert loads(text).weather == name


@pytest.mark.parametrize("value", ["0", "8", "9", "-1", "true", '"manual"', '"3"', "2.5"])
def test_weather_key_errors_name_file_line_and_key(value):
    text = f'duration_s = 1\n[autopilot]\nlaw = "planned"\nweather = {value}\n'
    if value == '"3"':  # the digit as a string is the command line's spelling; the file takes the integer
        assert loads(text).weather == "3"
        return
    with pytest.raises(ScenarioError) as exc:
        loads(text, "x.toml")
    msg = str(exc.value)
    assert msg.startswith('x.toml:4: autopilot.weather: must be "off", an integer 1..7 or "auto"'), msg
    assert "\n" not in msg


def test_run_with_weather_auto_boots_the_sea_law_and_records_it(tmp_path, capsys):
    f = tmp_path / "weather.toml"
    f.write_text(SEA)
    runs = {}
    for weather in ("off", "auto"):
        out = tmp_path / weather
        args = ["run", str(f), "--out", str(out), "--json", "--no-progress"]
        if weather != "auto":  # the default
            args += ["--weather", weather]
        assert cli.main(args) == 0
        m = json.loads(capsys.readouterr().out)
        assert m["weather"] == weather
        assert json.loads((out / "metrics.json").read_text())["weather"] == weather
        booted = SettingsStore(FileEeprom(out / drive.SETTINGS_FILE)).load().settings
        assert booted.weather == (8 if weather == "auto" else 0)
        assert ("weather = \"off\"" in (out / "scenario.toml").read_text()) == (weather == "off")
        assert "weather" in (out / "report.md").read_text()
        runs[weather] = m
    # the sea law steers differently from the calm law in a seaway (after the calm law's first minute from
    # engage: Config.swh, core change 11)
    assert runs["auto"]["rudder_travel_deg"] != runs["off"]["rudder_travel_deg"]


def test_cli_weather_option_and_user_errors(tmp_path, capsys):
    from stand.crossing import scenario_for

    sc = scenario_for(cli.build_parser().parse_args(["crossing", "--weather", "auto"]))
    assert sc.weather == "auto"
    sc = scenario_for(cli.build_parser().parse_args(["crossing", "--weather", "4"]))
    assert sc.weather == "4"
    for sub in (["crossing"], ["run", "steps-1"]):
        assert cli.main([*sub, "--weather", "9", "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.strip().count("\n") == 0 and "Traceback" not in err
        assert '--weather must be "off", an integer 1..7 or "auto" (got \'9\')' in err
    bad = tmp_path / "bad.toml"
    bad.write_text('duration_s = 10\n[autopilot]\nweather = "stormy"\n')
    assert cli.main(["run", str(bad), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "bad.toml:3: autopilot.weather: must be" in err and "Traceback" not in err


def test_campaign_weather_override():
    camp = C.loads('scenarios = ["steps-1"]\nduration = "00:01:00"\n[matrix]\nweather = ["off", 2, "auto"]\n',
                   "t.toml")
    assert [r.scenario.weather for r in camp.runs] == ["off", "2", "auto"]
    with pytest.raises(C.CampaignError) as e:
        C.loads('scenarios = ["steps-1"]\n[matrix]\nweather = ["off", 12]\n', "t.toml")
    assert str(e.value).startswith('t.toml:3: matrix.weather: must be "off", an integer 1..7 or "auto"')
