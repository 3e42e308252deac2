"""The run loop on a stand double: timeline through the Stand API, the run folder, metrics keys."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from stand_fakes import factory

from stand import dispatch, drive
from stand.scenario import loads

KEYS = {
    "legs",
    "course_changes",
    "max_rudder_deg",
    "max_rudder_rate_deg_s",
    "controllers_used",
    "switches",
    "alarms",
    "sim_time_s",
    "wall_time_s",
}
LEG_KEYS = {"from", "to", "distance_km", "time_h", "heading_rms_deg", "heading_max_deg"}

STEPS = """
name = "t"
duration = "00:20:00"
[initial]
heading_deg = 90
speed_m_s = 7
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 120
action = "heading"
heading_deg = 120
[[event]]
t = 300
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 20
[[event]]
t = 400
action = "speed"
speed_m_s = 3
[[event]]
t = 900
action = "ack"
"""


def test_scenario_run_writes_the_folder(tmp_path):
    made = []
    sc = loads(STEPS, "t.toml")
    m = drive.run(sc, tmp_path, drive.RunSetup(progress=False, stand_factory=factory(made)))
    s = made[0]
    assert s.closed
    sent = [name for name, _ in s.panel.sent]
    assert sent[:2] == ["engage", "set_heading"] and "ack" in sent
    assert s.injected == [("gyro", {"mode": "dropout"})] and s.cleared == ["gyro"]
    assert KEYS <= set(m) and LEG_KEYS <= set(m["legs"][0])
    assert m["sim_time_s"] == pytest.approx(1200.0, abs=0.2)
    assert len(m["course_changes"]) == 1 and m["course_changes"][0]["change_deg"] == pytest.approx(30.0)
    assert m["course_changes"][0]["overshoot_deg"] >= 0.0
    assert m["max_rudder_deg"] <= 10.0 + 1e-6 and m["max_rudder_deg"] > 1.0
    assert m["max_rudder_rate_deg_s"] <= 5.0 + 1e-6
    assert m["switches"] >= 1 and 2 in m["controllers_used"]
    for name in ("timeseries.csv", "metrics.json", "report.md", "scenario.toml"):
        assert (tmp_path / name).exists(), name
    assert json.loads((tmp_path / "metrics.json").read_text())["switches"] == m["switches"]
    for p in ("yaw", "rudder", "controller", "speed", "track"):
        assert (tmp_path / "plots" / f"{p}.png").stat().st_size > 5000
    report = (tmp_path / "report.md").read_text()
    assert "![yaw](plots/yaw.png)" in report and "| 0.033 | 90.0 | 120.0 | +30.0 |" in report
    again = loads((tmp_path / "scenario.toml").read_text(), "again.toml")
    assert [e.action for e in again.events] == [e.action for e in sc.events]


def test_quick_crossing_sails_three_legs(tmp_path):
    sc = loads(
        '[route]\nname = "crossing"\nduration_scale = 0.004\n[[event]]\nt = 0\naction = "engage"\n', "c.toml"
    )
    m = drive.run(sc, tmp_path, drive.RunSetup(progress=False, stand_factory=factory(), paper_table=True))
    assert [(lg["from"], lg["to"]) for lg in m["legs"]] == [
        ("Oran", "Barcelona"),
        ("Barcelona", "La Spezia"),
        ("La Spezia", "Tunis"),
    ]
    assert all(lg["arrived"] for lg in m["legs"])
    assert m["legs"][0]["initial_bearing_deg"] == pytest.approx(20.5, abs=2.0)
    assert m["legs"][0]["distance_km"] == pytest.approx(678.6 * 0.004, rel=0.35)
    report = (tmp_path / "report.md").read_text()
    assert "paper: time | 16 h 00 min | 20 h 32 min | 19 h 28 min" in report


def test_fault_mapping_for_the_runtime():
    assert dispatch.fault_call("loss", {"percent": 20}) == ("bus", {"loss": 0.2})
    assert dispatch.fault_call("delay", {"delay_ms": 300}) == ("bus", {"delay": 0.3})
    kind, kw = dispatch.fault_call("spike", {"sensor": "gyro", "magnitude": 30, "period_s": 20})
    assert (
        kind == "gyro"
        and kw["mode"] == "spike"
        and kw["magnitude"]["heading"] == pytest.approx(math.radians(30))
    )
    assert dispatch.fault_call("nan", {"sensor": "log"}) == ("log", {"mode": "nan"})
    assert dispatch.fault_call("gear_failure", {"mode": "stuck"}) == ("gear", {"mode": "stuck"})
    # the WMO names of the plant's one sea-state table (5-9 all ran "rough" before)
    assert [drive.sea_preset(k) for k in (0, 4, 5, 7, 9)] == [
        "calm (glassy)", "moderate", "rough", "high", "phenomenal"]
    values = drive.stand_config_values(loads("duration_s = 1\n[sea]\ncurrent_dir_deg = 90\n"), Path("."), {})
    assert math.isclose(values["current_set"], math.pi / 2)


def test_compare_two_runs(tmp_path, capsys):
    from stand import cli

    sc = loads(STEPS, "t.toml")
    drive.run(sc, tmp_path / "a", drive.RunSetup(progress=False, stand_factory=factory()))
    sc.events[1].params["heading_deg"] = 150.0
    drive.run(sc, tmp_path / "b", drive.RunSetup(progress=False, stand_factory=factory()))
    assert (
        cli.main(
            ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "c"), "--json"]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["a"]["label"] == "a" and "heading_rms_deg" in out["a"]["metrics"]
    assert out["diff"]["max_overshoot_deg"] == pytest.approx(
        out["b"]["metrics"]["max_overshoot_deg"] - out["a"]["metrics"]["max_overshoot_deg"]
    )
    md = (tmp_path / "c" / "compare.md").read_text()
    assert "| largest overshoot at a course change [deg] |" in md
    assert (tmp_path / "c" / "compare_error.png").stat().st_size > 5000
    assert cli.main(["compare", str(tmp_path / "a"), str(tmp_path / "nope")]) == 2
    assert "nope: not a run folder" in capsys.readouterr().err
