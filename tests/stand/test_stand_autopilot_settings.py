"""The autopilot as commissioned on the stand: rudder limit at the gear stops, core, switching."""

from __future__ import annotations

import json
import math

import pytest

from stand import cli, drive
from stand.scenario import ScenarioError, loads

RAD = math.pi / 180.0


def test_rudder_limit_defaults_to_the_gear_stops():
    assert loads("duration_s = 1\n").autopilot_rudder_limit_deg == pytest.approx(10.0)  # container: mss
    assert loads('duration_s = 1\n[plant]\nmodel = "paper"\n').autopilot_rudder_limit_deg == pytest.approx(
        35.0
    )
    s = loads('duration_s = 1\n[plant]\nsteering = "paper"\n')  # container hull, the paper's gear
    assert s.gear_max_deg == pytest.approx(35.0) and s.rudder_limit_deg is None
    s = loads("duration_s = 1\n[autopilot]\nrudder_limit_deg = 7.5\n")
    assert s.autopilot_rudder_limit_deg == 7.5


@pytest.mark.parametrize(
    "value, needle",
    [
        ("12", "x.toml:4: autopilot.rudder_limit_deg: must be <= 10 deg, the steering gear's maximum angle"),
        ("0", "x.toml:4: autopilot.rudder_limit_deg: must be > 0 deg"),
        ("-3", "x.toml:4: autopilot.rudder_limit_deg: must be > 0 deg"),
        ("0.5", "x.toml:4: autopilot.rudder_limit_deg: must be >= 1 deg"),
        ('"ten"', "x.toml:4: autopilot.rudder_limit_deg: must be a number"),
    ],
)
def test_rudder_limit_validation_names_key_and_line(value, needle):
    text = f'duration_s = 1\n[autopilot]\nbank = "linearized"\nrudder_limit_deg = {value}\n'
    with pytest.raises(ScenarioError) as exc:
        loads(text, "x.toml")
    assert needle in str(exc.value)


def test_rudder_limit_up_to_the_paper_gear():
    assert loads('duration_s = 1\n[plant]\nmodel = "paper"\n[autopilot]\nrudder_limit_deg = 35\n')
    with pytest.raises(ScenarioError, match=r"x.toml:3: plant.steering: unknown steering gear profile"):
        loads('duration_s = 1\n[plant]\nsteering = "hydraulic"\n', "x.toml")


def test_core_key():
    assert loads("duration_s = 1\n").core == "fixed"
    assert loads('duration_s = 1\n[autopilot]\ncore = "twin"\n').core == "twin"
    assert loads('duration_s = 1\n[autopilot]\ncore = "c"\n').core == "c"
    assert loads('duration_s = 1\n[autopilot]\ncore = "python"\n').core == "python"
    with pytest.raises(
        ScenarioError, match=r"x.toml:3: autopilot.core: must be one of fixed, c, python, twin"
    ):
        loads('duration_s = 1\n[autopilot]\ncore = "analog"\n', "x.toml")


def test_dumps_keeps_limit_and_core():
    from stand.scenario import dumps

    s = loads('duration_s = 1\n[autopilot]\nrudder_limit_deg = 8\ncore = "twin"\n')
    again = loads(dumps(s))
    assert again.rudder_limit_deg == 8.0 and again.core == "twin"
    # c and python are builds of the one integer core: the as-run scenario leaves the choice to the default
    assert loads(dumps(loads('duration_s = 1\n[autopilot]\ncore = "python"\n'))).core == "fixed"


def test_persisted_settings_of_a_run(tmp_path):
    from firmware.hal.settings_file import SettingsFile
    from firmware.settings import DEFAULTS

    s = loads("duration_s = 1\n")
    path = drive.write_settings(s, tmp_path)
    got = SettingsFile(str(path)).settings
    assert got.rudder_limit == round(10 * RAD / 1e-4) == 1745
    assert (got.hysteresis, got.dwell) == (DEFAULTS.hysteresis, DEFAULTS.dwell)
    plain = drive.autopilot_settings(loads('duration_s = 1\n[autopilot]\nswitching = "plain"\n'))
    assert (plain.hysteresis, plain.dwell) == (0, 0)
    assert plain.bumpless == 0 and got.bumpless == DEFAULTS.bumpless == 1
    assert "no bumpless transfer" in drive.switching_rule(
        loads('duration_s = 1\n[autopilot]\nswitching = "plain"\n')
    )
    paper = drive.autopilot_settings(loads('duration_s = 1\n[plant]\nmodel = "paper"\n'))
    assert paper.rudder_limit == round(35 * RAD / 1e-4)


def test_cli_rudder_limit_override_and_errors(capsys):
    from stand.crossing import scenario_for

    parser_args = cli.build_parser().parse_args(["crossing", "--rudder-limit", "8", "--core", "twin"])
    sc = scenario_for(parser_args)
    assert sc.rudder_limit_deg == 8.0 and sc.core == "twin"
    assert cli.main(["crossing", "--rudder-limit", "15", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--rudder-limit must be <= 10 deg" in err and "Traceback" not in err
    assert cli.main(["run", "steps-1", "--rudder-limit", "0", "--no-progress"]) == 2
    assert "--rudder-limit must be > 0" in capsys.readouterr().err


SHORT = """
name = "limit"
duration_s = 60
[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 2.5
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 5
action = "heading"
heading_deg = 150
"""


def test_the_autopilot_boots_with_the_gear_limit(tmp_path, capsys):
    """On the real stand, a harbour turn at 2.5 m/s: the core's limit is the gear's 10 deg (the firmware's
    default would be 20), the orders stay inside it; --rudder-limit 6 holds them at 6 deg. With the paper's
    law, which asks for the limit in this turn (the planned law plans the turn inside it)."""
    f = tmp_path / "limit.toml"
    f.write_text(SHORT.replace("[initial]", '[autopilot]\nlaw = "paper"\n[initial]'))
    out = tmp_path / "run"
    assert cli.main(["run", str(f), "--out", str(out), "--json", "--no-progress"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["autopilot_rudder_limit_deg"] == pytest.approx(10.0) and m["core"] == "fixed"
    assert m["law"] == "paper"
    assert 9.5 < m["max_rudder_order_deg"] <= 10.0 + 1e-6
    orders = [float(r["rudder_order_deg"]) for r in _rows(out)]
    assert max(abs(o) for o in orders) <= 10.0 + 1e-3
    assert (out / drive.SETTINGS_FILE).exists()
    out2 = tmp_path / "run8"
    assert (
        cli.main(["run", str(f), "--out", str(out2), "--json", "--no-progress", "--rudder-limit", "6"]) == 0
    )
    m2 = json.loads(capsys.readouterr().out)
    assert m2["autopilot_rudder_limit_deg"] == 6.0
    orders = [float(r["rudder_order_deg"]) for r in _rows(out2)]
    assert 5.5 < max(abs(o) for o in orders) <= 6.0 + 1e-3


def _rows(folder):
    import csv

    with (folder / "timeseries.csv").open() as fh:
        return [r for r in csv.DictReader(fh) if r.get("rudder_order_deg") not in (None, "")]


@pytest.mark.parametrize("switching, hyst, dwell, bumpless", [("plain", 0, 0, 0), (None, 20, 100, 1)])
def test_the_booted_core_has_the_switching_rule(tmp_path, switching, hyst, dwell, bumpless):
    """The in-process autopilot boots from the run's settings file: plain = the paper's switching."""
    sc = loads("duration_s = 1\n" + (f'[autopilot]\nswitching = "{switching}"\n' if switching else ""))
    stand = drive.make_stand(sc, tmp_path, {})
    try:
        cfg = stand.core_config
        assert (cfg.hyst, cfg.dwell_ticks, cfg.bumpless) == (hyst, dwell, bumpless)
        assert cfg.rudder_limit == 1745
        stand.tick()
        assert stand.autopilot.state.rudder_limit == 1745
    finally:
        stand.close()


def test_compare_trace_differences():
    from stand.compare import trace_diffs, trace_table

    n = 5
    a = {
        "t": [float(i) for i in range(n)],
        "heading_deg": [359.0, 0.0, 1.0, 2.0, 3.0],
        "error_deg": [0.0] * n,
        "rudder_order_deg": [1.0, 2.0, 3.0, 4.0, 5.0],
        "rudder_angle_deg": [0.0] * n,
        "controller": [1.0, 1.0, 2.0, 2.0, 2.0],
    }
    b = {k: list(v) for k, v in a.items()}
    b["t"] = [float(i) for i in range(1, n + 1)]  # one sample later: 4 common samples (t = 1..4)
    b["heading_deg"] = [0.5, 1.0, 2.0, 3.0, 4.0]
    b["rudder_order_deg"] = [2.0, 3.5, 4.0, 2.0, 9.0]
    b["controller"] = [1.0, 1.0, 2.0, 2.0, 2.0]
    d = trace_diffs(a, b)
    assert d["samples"] == 4
    # common t = 1, 2, 3, 4: a's rows 1..4 against b's rows 0..3
    assert d["heading_deg"]["max_abs"] == pytest.approx(0.5) and d["heading_deg"]["t_max_s"] == 1.0
    assert d["rudder_order_deg"]["max_abs"] == pytest.approx(3.0) and d["rudder_order_deg"]["t_max_s"] == 4.0
    assert d["controller_differs"] == 1  # t = 2: a 2, b 1
    assert any("rudder order" in r for r in trace_table(d))
    wrap = trace_diffs({**a, "t": [0.0], "heading_deg": [359.5]}, {**a, "t": [0.0], "heading_deg": [0.5]})
    assert wrap["heading_deg"]["max_abs"] == pytest.approx(1.0)


def test_the_law_reaches_the_booted_core(tmp_path):
    """`[autopilot] law`: the settings file the autopilot boots from carries it (default: planned); the
    order's rate limit is the gear's rate (mss: 5 deg/s)."""
    for text, law in (("", 1), ('[autopilot]\nlaw = "paper"\n', 0), ('[autopilot]\nlaw = "planned"\n', 1)):
        sc = loads("duration_s = 1\n" + text)
        stand = drive.make_stand(sc, tmp_path / str(law), {})
        try:
            cfg = stand.core_config
            assert cfg.law == law
        finally:
            stand.close()
    assert drive.autopilot_settings(loads("duration_s = 1\n")).gear_rate == 50


def test_law_option_and_scenario_key_errors(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('duration_s = 1\n[autopilot]\nlaw = "fuzzy"\n')
    assert cli.main(["run", str(f), "--no-progress"]) == 2
