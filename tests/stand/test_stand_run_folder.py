"""Run folders (issue 14 item 5): settings.eeprom names the bank the run used, a failed run marks its
folder failed, report.md summarises the navigator's timeline (every event in timeline.csv), scenario.toml
is valid TOML whatever the description, the compare track plot has a title and equal scales, the yaw plot
shows a 10 deg error and draws a heading to steer of 000 beside a heading of 359."""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import matplotlib.figure
import numpy as np
import pytest
from stand_fakes import factory

from firmware.settings import FileEeprom, SettingsStore
from stand import compare, drive, plots
from stand.scenario import ScenarioError, loads

SHORT = """
name = "short"
description = '''first line
second line with "quotes" and a \\\\ backslash'''
duration = "00:05:00"
[initial]
heading_deg = 90
speed_m_s = 7
[[event]]
t = 0
action = "engage"
heading_deg = 90
"""

QUICK = '[route]\nname = "crossing"\nduration_scale = 0.004\n[[event]]\nt = 0\naction = "engage"\n'


def _bank_in(path: Path) -> str:
    return SettingsStore(FileEeprom(path)).load().settings.bank


def test_settings_eeprom_names_the_bank_the_run_used(tmp_path):
    sc = loads(SHORT, "s.toml")
    assert sc.bank == "linearized"
    assert _bank_in(drive.write_settings(sc, tmp_path / "a")) == "linearized"  # today: "paper"
    sc = loads(SHORT.replace("[initial]", '[autopilot]\nbank = "fixed-unom"\n[initial]'), "s.toml")
    assert _bank_in(drive.write_settings(sc, tmp_path / "b")) == "fixed-unom.toml"


def test_a_failed_run_marks_its_folder_failed(tmp_path):
    out = tmp_path / "run"
    sc = loads(SHORT, "s.toml")
    drive.run(sc, out, drive.RunSetup(progress=False, stand_factory=factory()))
    assert (out / "metrics.json").exists() and not (out / "FAILED").exists()

    def broken(sc, run_dir, initial):  # the stand cannot be set up (a bus that does not open)
        raise ScenarioError("s.toml: cannot set up the stand: OSError: no such bus")

    with pytest.raises(ScenarioError):
        drive.run(sc, out, drive.RunSetup(progress=False, stand_factory=broken))
    # the earlier run's metrics do not stay beside a failed run, and the folder says it failed
    assert not (out / "metrics.json").exists()
    assert "no such bus" in (out / "FAILED").read_text()
    assert (out / "report.md").read_text().startswith("# FAILED")
    assert not list((out / "plots").glob("*.png"))

    made: list = []
    make = factory(made)

    def fails_later(sc, run_dir, initial):  # an error in the loop, after some ticks
        stand = make(sc, run_dir, initial)
        tick = stand.tick

        def tick_then_fail() -> None:
            if stand.sim_time > 60.0:
                raise RuntimeError("the autopilot process died")
            tick()

        stand.tick = tick_then_fail
        return stand

    with pytest.raises(RuntimeError):
        drive.run(sc, tmp_path / "later", drive.RunSetup(progress=False, stand_factory=fails_later))
    assert "the autopilot process died" in (tmp_path / "later" / "FAILED").read_text()
    assert not (tmp_path / "later" / "metrics.json").exists()
    assert made[0].closed  # the stand was closed all the same


def test_the_report_summarises_the_navigators_timeline_and_the_csv_has_it_all(tmp_path):
    sc = loads(QUICK, "c.toml")
    m = drive.run(sc, tmp_path, drive.RunSetup(progress=False, stand_factory=factory(), paper_table=True))
    with (tmp_path / "timeline.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(m["events"]) and rows[0].keys() == {"t_s", "event"}
    report = (tmp_path / "report.md").read_text()
    timeline = report.split("## Timeline (applied)")[1]
    table = [ln for ln in timeline.splitlines() if ln.startswith("| ") and not ln.startswith("| t [s]")]
    reaims = sum(1 for r in rows if r["event"].startswith("navigator: course to"))
    # the navigator re-aims only a ship that has steadied on its order (crosslaw): 2 in this run (was 20+);
    # the folding of many re-aims at one waypoint: test_summarise_timeline_folds_the_reaims_at_one_waypoint
    assert reaims >= 1
    assert 0 < len(table) <= len(rows)  # folded where re-aims repeat at a waypoint (none to fold here)
    assert "timeline.csv" in timeline


def test_summarise_timeline_folds_the_reaims_at_one_waypoint():
    from stand.report import summarise_timeline

    ev = [
        {"t_s": 0.0, "event": "engage (AUTO)"},
        {"t_s": 5.0, "event": "navigator: course to B, heading 20.0 deg"},
        {"t_s": 10.0, "event": "navigator: course to B, heading 19.0 deg"},
        {"t_s": 12.0, "event": "navigator: speed order 6.00 m/s (0.86 U_nom)"},
        {"t_s": 15.0, "event": "navigator: heading 19.0 deg (again)"},
        {"t_s": 20.0, "event": "navigator: course to B, heading 18.0 deg"},
        {"t_s": 30.0, "event": "navigator: arrived at B, heading 60.0 deg"},
        {"t_s": 35.0, "event": "navigator: course to C, heading 61.0 deg"},
        {"t_s": 40.0, "event": "fault dropout: inject('gyro', {'mode': 'dropout'})"},
    ]
    assert summarise_timeline(ev) == [
        ("0.0", "engage (AUTO)"),
        ("5.0-20.0", "navigator: course to B, heading 20.0 -> 18.0 deg (4 orders)"),
        ("12.0", "navigator: speed order 6.00 m/s (0.86 U_nom)"),
        ("30.0", "navigator: arrived at B, heading 60.0 deg"),
        ("35.0", "navigator: course to C, heading 61.0 deg"),
        ("40.0", "fault dropout: inject('gyro', {'mode': 'dropout'})"),
    ]


def test_scenario_toml_written_back_is_valid_toml_with_a_multi_line_description(tmp_path):
    sc = loads(SHORT, "s.toml")
    assert "\n" in sc.description
    drive.run(sc, tmp_path, drive.RunSetup(progress=False, stand_factory=factory()))
    text = (tmp_path / "scenario.toml").read_text()
    tomllib.loads(text)  # today: "Illegal character '\n'"
    again = loads(text, str(tmp_path / "scenario.toml"))
    assert again.description == sc.description
    assert [(e.t, e.action, e.params) for e in again.events] == [(e.t, e.action, e.params) for e in sc.events]
    assert "[[event]]" in text


@pytest.fixture
def saved(monkeypatch):
    """The figures the plotting code saves (their axes stay readable after plt.close)."""
    figs: list[matplotlib.figure.Figure] = []
    real = matplotlib.figure.Figure.savefig

    def keep(self, *a, **kw):  # type: ignore[no-untyped-def]
        figs.append(self)
        return real(self, *a, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    return figs


def test_compare_track_plot_has_a_title_and_equal_scales(tmp_path, saved):
    t = list(np.arange(0.0, 100.0, 1.0))
    cols = {
        "t": t,
        "lat": list(44.0 + np.arange(100) * 1e-4),
        "lon": list(9.0 + np.arange(100) * 1e-4),
        "error_deg": [0.0] * 100,
        "rudder_angle_deg": [0.0] * 100,
        "controller": [1] * 100,
        "stw_m_s": [5.0] * 100,
    }
    made = compare.plots(cols, cols, "run A", "run B", tmp_path)
    assert tmp_path / "compare_track.png" in made
    ax = saved[-1].axes[0]
    assert ax.get_title() == "track: run A vs run B"
    assert ax.get_aspect() == pytest.approx(1.0 / math.cos(math.radians(44.005)), rel=1e-3)


def test_yaw_plot_shows_a_ten_degree_error_and_draws_000_beside_359(tmp_path, saved):
    t = np.arange(0.0, 600.0, 1.0)
    heading = (359.0 + 10.0 * np.sin(t / 60.0)) % 360.0  # 349..9 deg: a 10 deg error around north
    cols = {
        "t": list(t),
        "heading_deg": list(heading),
        "heading_to_steer_deg": [0.0] * len(t),
        "setpoint_deg": [0.0] * len(t),
    }
    plots.plot_yaw(cols, tmp_path / "yaw.png")
    top, err_ax = saved[-1].axes[:2]
    lo, hi = top.get_ylim()
    assert hi - lo < 60.0  # today: the fixed 0..360 axis, where 10 deg is 3 % of the height
    lines = {ln.get_label(): np.asarray(ln.get_ydata(), dtype=float) for ln in top.get_lines()}
    hd, hts = lines["heading (gyro, true)"], lines["heading to steer"]
    assert np.nanmax(np.abs(hts - hd)) < 11.0  # 000 is drawn beside 359 (today at 0, the heading at 359)
    assert np.nanmax(np.abs(np.diff(hd))) < 5.0  # the heading is drawn continuous through north
    e_lo, e_hi = err_ax.get_ylim()
    assert e_hi >= 10.0 and e_lo <= -10.0 and e_hi - e_lo < 40.0


def test_an_autopilot_process_names_a_bank_file_by_its_name_in_the_settings(tmp_path, capsys):
    """`autopilot run --settings F --bank PATH.toml` (the stand's external autopilot) stores the bank file's
    name, not its path cut to the store's 20 bytes (24 up to settings format 4)."""
    from firmware.cli import main as autopilot
    from firmware.settings import bank_name
    from stand.scenario import banks_dir

    bank = str(banks_dir() / "fixed-unom.toml")
    store = tmp_path / "settings.eeprom"
    tag = f"bank-{id(tmp_path)}"
    argv = ["run", "--can", f"virtual:{tag}", "--nmea", f"local:{tag}", "--clock", "realtime"]
    argv += ["--duration", "0.2", "--settings", str(store), "--bank", bank, "--json"]
    assert autopilot(argv) == 0
    capsys.readouterr()
    assert _bank_in(store) == "fixed-unom.toml" == bank_name(bank)  # today: the path's first 24 bytes
    assert bank_name("linearized") == "linearized" and len(bank_name("x" * 40 + ".toml").encode()) == 20
