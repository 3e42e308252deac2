"""`autopilot run` and `ship-plant run`: help, bad options, a short lockstep run between two processes."""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import pytest

from firmware.cli import main as autopilot_main
from plant_emulator.cli import main as plant_main


@pytest.mark.parametrize("main", [autopilot_main, plant_main])
def test_run_help(main, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "--can" in out and "--nmea" in out and "--heading-from" in out and "--clock" in out


@pytest.mark.parametrize(
    "main,argv",
    [
        (autopilot_main, ["run", "--bogus"]),
        (autopilot_main, ["run", "--clock", "sometimes"]),
        (autopilot_main, ["run", "--ts", "5", "--can", "virtual:x", "--nmea", "local:x"]),
        (autopilot_main, ["run", "--accept-from", "addr:999", "--can", "virtual:x", "--nmea", "local:x"]),
        (autopilot_main, ["run", "--can", "carrier-pigeon", "--nmea", "local:x"]),
        (autopilot_main, ["run", "--can", "virtual:x", "--nmea", "nowhere:1"]),
        (plant_main, ["run", "--heading-from", "morse"]),
        (plant_main, ["run", "--h", "-1"]),
        (plant_main, ["run", "--ts", "0.15", "--can", "virtual:x", "--nmea", "none"]),
        (plant_main, ["run", "--can", "carrier-pigeon"]),
    ],
)
def test_bad_options_exit_2_one_line(main, argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and "Traceback" not in "\n".join(err)
    assert "error" in err[-1]


def test_two_cli_processes_lockstep_n2k_over_zenoh(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    can_spec = f"zenoh:tcp/127.0.0.1:{port}"
    plant = subprocess.Popen(
        [sys.executable, "-m", "plant_emulator.cli", "run", "--can", can_spec, "--nmea", "none", "--clock",
         "lockstep", "--model", "paper", "--heading-from", "n2k", "--speed-from", "n2k", "--duration", "5",
         "--wait-autopilot", "60", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    ap = subprocess.Popen(
        [sys.executable, "-m", "firmware.cli", "run", "--can", can_spec, "--nmea", f"udp:127.0.0.1:{port}",
         "--heading-from", "n2k", "--speed-from", "n2k", "--clock", "lockstep", "--bank", "paper",
         "--idle-timeout", "3", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        p_out, p_err = plant.communicate(timeout=90)
        a_out, a_err = ap.communicate(timeout=30)
    finally:
        for p in (plant, ap):
            if p.poll() is None:
                p.kill()
    assert plant.returncode == 0, p_err.decode()
    assert ap.returncode == 0, a_err.decode()
    ps = json.loads(p_out)
    asum = json.loads(a_out)
    assert ps["ticks"] == 50 and ps["missed_ticks"] == 0
    assert asum["ticks"] == 50 and asum["hal"]["accepted"]["heading"] == 50


def test_autopilot_realtime_task_loop_reports_jitter(capsys):
    rc = autopilot_main(["run", "--can", "virtual:rt-test", "--nmea", "local:rt-test", "--clock", "realtime",
                         "--bank", "paper", "--duration", "1.0", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert 8 <= out["ticks"] <= 11
    task = out["task"]
    assert task["jitter_us_median"] is not None and task["jitter_us_median"] >= 0
    assert task["overruns"] >= 0 and task["exec_us_median"] > 0
    assert out["hal"]["accepted"] == {}  # nothing on the bus: no input, nothing invented


def test_plant_lockstep_without_autopilot_exits_2(capsys):
    rc = plant_main(["run", "--can", "virtual:lonely", "--nmea", "none", "--clock", "lockstep",
                     "--model", "paper", "--wait-autopilot", "0.3"])
    assert rc == 2
    assert "no autopilot" in capsys.readouterr().err
