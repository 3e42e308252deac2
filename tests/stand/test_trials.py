"""`stand trials`: the sea trials at a speed, on the stand, identified by `autopilot identify` from the run
folder's candump.log.gz alone (calm water: identified; sea state 4 with a current: refused, the seaway's yaw
drowns the PRBS: README, issue 15)."""

from __future__ import annotations

import json

import pytest

from firmware.cli import main as autopilot
from firmware.design.banks import linearized_bank
from stand.cli import main as stand
from stand.trials import parse_speeds


def test_the_two_level_trial_is_in_the_scenario():
    from stand import scenario as S
    from stand import trials as TR

    sc = S.loads(TR.scenario_text("container", 7.0, amplitude_deg=1.0, levels=2), "t.toml")
    ev = [e for e in sc.events if e.action == "trial"]
    assert len(ev) == 1 and ev[0].params["levels"] == 2 and ev[0].params["amplitude_deg"] == 1.0
    assert "levels" not in TR.scenario_text("container", 7.0)


def test_speeds_parse_and_bad_ones_are_refused(capsys):
    assert parse_speeds("3.5, 0.8u,1.5U", 7.0) == [3.5, 5.6, 10.5]
    for bad in ("", "7,,8", "fast", "30", "7,7"):
        assert stand(["trials", "--speeds", bad, "--out", "/tmp/never"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("stand: error: --speeds") and len(err.strip().splitlines()) == 1


def test_trials_identify_k_and_t_of_the_linearisation(tmp_path, capsys):
    out = tmp_path / "trials"
    assert stand(["trials", "--speeds", "5.6", "--out", str(out), "--no-progress", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sea_state"] == 0 and summary["current_kn"] == 0
    (run,) = summary["speeds"]
    assert run["ended_in"] == "STANDBY"  # the trial handed back by itself
    assert run["trial_end_s"] - run["trial_start_s"] <= 600.0
    folder = out / run["folder"]
    assert (folder / "candump.log.gz").is_file() and (folder / "scenario.toml").is_file()
    assert json.loads((out / "trials.json").read_text()) == summary
    assert autopilot(["identify", str(out), "--json"]) == 0
    (p,) = json.loads(capsys.readouterr().out)["points"]
    ref = next(q for q in linearized_bank().points if abs(q.speed - 5.6) < 1e-6)
    assert p["speed"] == pytest.approx(5.6, rel=0.02)
    assert p["K"] == pytest.approx(ref.K, rel=0.05)
    assert p["T"] == pytest.approx(ref.T, rel=0.10)


def test_a_sea_state_4_trial_is_refused_not_identified_30_percent_off(tmp_path, capsys):
    """Sea state 4 with 1 kn of current at 5.6 m/s (seed 1): main printed K 44 % and T 32 % under the
    linearisation; the refits under the log's own residual show it cannot identify, and it says so."""
    out = tmp_path / "trials"
    assert stand(["trials", "--speeds", "5.6", "--sea", "4", "--out", str(out), "--no-progress",
                  "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sea_state"] == 4 and summary["current_kn"] == 1.0
    assert autopilot(["identify", str(out), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""  # no numbers
    assert "the yaw disturbance drowns the trial's excitation" in cap.err
    assert len(cap.err.strip().splitlines()) == 1
    # the Cramer-Rao bound under this log's disturbance: beyond the goal in 8 minutes, and how long
    assert "Cramer-Rao bound" in cap.err and "need a PRBS of about" in cap.err
    # the wind instrument on the bus (130306 apparent wind from address 14, 10 Hz) and read
    from firmware import identify as logs

    s = logs.read_series(out / "trial-5.6" / "candump.log.gz")
    assert len(s.wind) > 9 * len(s.stw) and len(s.cogsog) > 0
