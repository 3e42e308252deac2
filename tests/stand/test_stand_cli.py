"""The subcommands end to end on the real stand runtime (embedded default): a short scenario."""

from __future__ import annotations

import json

import pytest

from bus.logfiles import log_path, read_log_text
from stand import cli

SHORT = """
name = "short"
duration_s = 90
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 7.0
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 20
action = "heading"
heading_deg = 100
[[event]]
t = 40
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 5
"""


def test_stand_run_json_on_the_runtime(tmp_path, capsys):
    f = tmp_path / "short.toml"
    f.write_text(SHORT)
    out = tmp_path / "run"
    assert cli.main(["run", str(f), "--out", str(out), "--json", "--no-progress"]) == 0
    stdout = capsys.readouterr().out
    assert stdout.count("\n") == 1
    m = json.loads(stdout)
    assert m["sim_time_s"] == pytest.approx(90.0, abs=0.2)
    assert m["controllers_used"] == [3]  # 7 m/s = U_nom: the paper's controller 3 (0.8-1.2 U_nom)
    assert m["course_changes"][0]["change_deg"] == pytest.approx(10.0, abs=0.1)
    assert 0.0 < m["max_rudder_deg"] <= 10.0 + 1e-6
    assert m["heading_rms_deg"] is not None
    for name in (
        "candump.log",
        "nmea0183.log",
        "timeseries.csv",
        "metrics.json",
        "report.md",
        "scenario.toml",
    ):
        assert log_path(out / name).stat().st_size > 0, name
    first = read_log_text(out / "candump.log").splitlines()[0]
    assert first.startswith("(") and " vcan0 " in first and "#" in first
    applied = [e["event"] for e in m["events"]]
    assert applied[0] == "engage (AUTO)" and any(e.startswith("fault dropout") for e in applied)


def test_user_errors_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('duration_s = 10\n[plant]\nmodel = "tanker"\n')
    assert cli.main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml:3: plant.model: must be one of container, paper" in err and "Traceback" not in err
    assert cli.main(["crossing", "--duration-scale", "0"]) == 2
    assert cli.main(["compare", str(tmp_path), str(tmp_path)]) == 2
    assert "no metrics.json" in capsys.readouterr().err
