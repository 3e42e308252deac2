"""`autopilot` console script: gains, design, settings, and the lazy run / export-c delegation."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from firmware import cli
from firmware.design.banks import PAPER_TABLE1


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    return json.loads(out)


def test_gains_json_paper_sign(capsys: pytest.CaptureFixture[str]) -> None:
    obj = _json(capsys, ["gains", "--bank", "paper", "--beta", "40", "--json"])
    assert obj["sign"] == "paper"
    pts = obj["points"]
    assert len(pts) == 4
    for i, p in enumerate(pts):
        assert set(p) >= {"speed_ratio", "K", "T", "beta", "Kp", "Ki", "Kd", "gamma", "fixed"}
        assert p["K"] == PAPER_TABLE1["K"][i]
        assert p["Kp"] == pytest.approx(PAPER_TABLE1["Kp"][i], rel=0.005)
        assert p["Kd"] == pytest.approx(PAPER_TABLE1["Kd"][i], rel=0.005)
        assert p["Ki"] == pytest.approx(PAPER_TABLE1["Ki"][i], rel=0.01)
        assert p["gamma"] == pytest.approx(13.33, rel=0.005)
        f = p["fixed"]
        assert f["kp_m"] > 0  # the core runs starboard-positive
        assert f["kp_m"] / 2 ** f["kp_s"] == pytest.approx(-p["Kp"], rel=1e-8)


def test_gains_linearized_and_text(capsys: pytest.CaptureFixture[str]) -> None:
    obj = _json(capsys, ["gains", "--bank", "linearized", "--json"])
    assert obj["sign"] == "starboard-positive" and obj["u_nom"] == 7.0
    assert all(p["Kp"] > 0 for p in obj["points"])
    assert cli.main(["gains"]) == 0
    assert "Kp" in capsys.readouterr().out


def test_design_json_and_markdown(capsys: pytest.CaptureFixture[str]) -> None:
    obj = _json(capsys, ["design", "--json", "--ts", "0.5"])
    assert obj["ts"] == 0.5
    assert all(r["max_mag_err_db"] < 1 and r["max_phase_err_deg"] < 5 for r in obj["discretisation"])
    assert len(obj["quantisation"]) == 4 * 8
    assert max(r["rel_err"] for r in obj["quantisation"]) < 1e-8
    assert obj["table1"][0]["Kp_rel"] < 0.005
    assert cli.main(["design"]) == 0
    assert "| quantity | storage |" in capsys.readouterr().out


@pytest.mark.parametrize("argv, msg", [
    (["gains", "--bank", "/no/such.toml"], "no such bank"),
    (["gains", "--ts", "5"], "task period"),
    (["gains", "--beta", "-3"], "beta"),
    (["design", "--bank", "nonsense"], "unknown bank 'nonsense': paper"),
])
def test_user_errors_exit_2(argv: list[str], msg: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err and err.count("\n") == 1


def test_settings_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from firmware.settings import DEFAULTS, FileEeprom, SettingsStore

    f = tmp_path / "ee.bin"
    assert cli.main(["settings", str(f), "--json"]) == 2  # no such file: not "defaults" (issue 14 item 2)
    assert "no such settings file" in capsys.readouterr().err
    f.write_bytes(b"")  # an erased store: no valid slot, the defaults and the alarm at boot
    obj = _json(capsys, ["settings", str(f), "--json"])
    assert obj["corrupt"] is True
    SettingsStore(FileEeprom(f)).save(DEFAULTS.with_changes(rudder_limit=1000))
    obj = _json(capsys, ["settings", str(f), "--json"])
    assert obj["corrupt"] is False and obj["settings"]["rudder_limit"] == 1000
    assert obj["settings"]["bumpless"] == 1
    SettingsStore(FileEeprom(f)).save(DEFAULTS.with_changes(hysteresis=0, dwell=0, bumpless=0))
    obj = _json(capsys, ["settings", str(f), "--json"])
    assert obj["settings"]["bumpless"] == 0 and obj["settings"]["dwell"] == 0
    assert obj["settings"]["law"] == 1  # the planned law: the default


def test_settings_set_law_and_weather(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "ee.bin"
    obj = _json(capsys, ["settings", str(f), "--set", "law=paper", "--set", "weather=auto", "--json"])
    assert obj["corrupt"] is False and obj["settings"]["law"] == 0 and obj["settings"]["weather"] == 8
    obj = _json(capsys, ["settings", str(f), "--set", "law=planned", "--set", "gear_rate=50", "--json"])
    assert obj["settings"]["law"] == 1 and obj["settings"]["gear_rate"] == 50
    assert obj["settings"]["weather"] == 8  # kept
    assert cli.main(["settings", str(f)]) == 0
    text = capsys.readouterr().out
    assert "law = 1 (planned)" in text and "weather = 8 (auto)" in text
    for bad in ("law=fuzzy", "nosuch=1", "gear_rate=99999", "weather=9", "law"):
        assert cli.main(["settings", str(f), "--set", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


def test_settings_set_turn_mode_and_radius(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "ee.bin"
    obj = _json(capsys, ["settings", str(f), "--set", "turn_mode=radius", "--set", "radius=1500", "--json"])
    assert obj["settings"]["turn_mode"] == 1 and obj["settings"]["radius"] == 1500
    assert cli.main(["settings", str(f)]) == 0
    assert "turn_mode = 1 (radius)" in capsys.readouterr().out
    for bad in ("turn_mode=2", "turn_mode=sideways", "radius=70000", "radius=-5"):
        assert cli.main(["settings", str(f), "--set", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


def test_run_and_export_c_delegate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "--help"])
    assert exc.value.code == 0
    assert "usage: autopilot run" in capsys.readouterr().out
    rc = cli.main(["export-c", str(tmp_path / "gen")])
    assert rc == 0
    assert any((tmp_path / "gen").iterdir())


def test_console_script_help() -> None:
    r = subprocess.run([sys.executable, "-m", "firmware.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "gains" in r.stdout


def test_closed_loop_and_twin_commands(capsys: pytest.CaptureFixture[str]) -> None:
    obj = _json(capsys, ["closed-loop", "--duration", "60", "--json"])
    assert len(obj["rows"]) == 12
    assert {r["change_deg"] for r in obj["rows"]} == {10.0, 30.0, 90.0}
    assert all(r["2dof_overshoot_deg"] == 0.0 for r in obj["rows"])
    assert cli.main(["closed-loop", "--duration", "30"]) == 0
    assert "| point (U/U_nom) |" in capsys.readouterr().out
    obj = _json(capsys, ["twin", "--hold", "5", "--json"])
    assert [r["point"] for r in obj["rows"]] == [1, 2, 3, 4]


def test_run_prints_its_summary_before_the_bus_closes(monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """A transport slow to shut down (Zenoh's session under load) must not cost the run's summary: a
    supervisor that kills the process once its wait runs out (stand/rig.py `close`) still reads it. The
    summary was printed after `bus.shutdown()`: the hostile Zenoh matrix's `summary is None` flake."""
    import can

    from firmware import run_cli

    seen_at_shutdown: list[str] = []

    def open_spec(spec: str) -> can.BusABC:
        bus = can.Bus(interface="virtual", channel="summary-before-close", receive_own_messages=False)
        real = bus.shutdown

        def shutdown() -> None:
            seen_at_shutdown.append(capsys.readouterr().out)
            real()

        bus.shutdown = shutdown  # type: ignore[method-assign]
        return bus

    monkeypatch.setattr(run_cli, "open_can_spec", open_spec)
    rc = cli.main(["run", "--can", "virtual:x", "--nmea", "none", "--heading-from", "n2k", "--speed-from",
                   "n2k", "--clock", "realtime", "--duration", "0.3", "--json"])
    assert rc == 0
    assert seen_at_shutdown, "the bus was never shut down"
    summary = json.loads(seen_at_shutdown[0].strip().splitlines()[-1])
    assert summary["ticks"] >= 1
