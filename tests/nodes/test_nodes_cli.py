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


def test_defaults_meet_across_processes():
    """`autopilot run` and `ship-plant run` with their defaults in two shells are on one bus (issue 14
    item 3): the CAN default crosses processes (not the in-process virtual:stand), the NMEA 0183 default is
    the same UDP address, which the autopilot binds and the plant talks to."""
    import argparse

    from bus.transports.can_spec import parse_can_spec
    from firmware.run_cli import add_run_arguments as ap_args
    from plant_emulator.run_cli import add_run_arguments as plant_args

    defaults = {}
    for name, add in (("autopilot", ap_args), ("plant", plant_args)):
        p = argparse.ArgumentParser()
        add(p)
        defaults[name] = p.parse_args([])
    a, p = defaults["autopilot"], defaults["plant"]
    assert a.can == p.can and parse_can_spec(a.can).kind == "zenoh"
    assert (a.nmea or ["udp:127.0.0.1:10110"]) == [p.nmea] == ["udp:127.0.0.1:10110"]
    assert a.clock == p.clock and a.heading_from == p.heading_from and a.speed_from == p.speed_from


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_shells_with_the_default_transports_talk(tmp_path):
    """Both nodes with their default options, real time, except the two port numbers (this machine runs
    other tests on the default ones): the plant hears the autopilot and exits 0."""
    can_spec, udp = f"zenoh:tcp/127.0.0.1:{_free_port()}", f"udp:127.0.0.1:{_free_port()}"
    ap = subprocess.Popen([sys.executable, "-m", "firmware.cli", "run", "--can", can_spec, "--nmea", udp,
                           "--duration", "60", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        plant = subprocess.run([sys.executable, "-m", "plant_emulator.cli", "run", "--can", can_spec,
                                "--nmea", udp, "--duration", "4", "--json"], capture_output=True, timeout=120)
    finally:
        ap.terminate()
        a_out, a_err = ap.communicate(timeout=30)
    assert plant.returncode == 0, plant.stderr.decode()
    ps = json.loads(plant.stdout)
    assert ps["autopilot_address"] is not None
    asum = json.loads(a_out)
    assert asum["hal"]["accepted"].get("heading", 0) > 0, asum  # the plant's HDT over the default UDP link


def test_plant_that_never_hears_an_autopilot_exits_2(capsys):
    rc = plant_main(["run", "--can", "virtual:lonely-rt", "--nmea", "none", "--model", "paper",
                     "--duration", "0.5", "--json"])
    assert rc == 2
    cap = capsys.readouterr()
    assert json.loads(cap.out)["ticks"] == 5  # the summary still comes
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "no autopilot heard on virtual:lonely-rt in 5 ticks" in err[0]
    assert "--no-autopilot" in err[0]
    assert plant_main(["run", "--can", "virtual:lonely-rt", "--nmea", "none", "--model", "paper",
                       "--duration", "0.5", "--no-autopilot"]) == 0


def test_lockstep_plant_whose_autopilot_never_answers_exits_2(capsys):
    """The autopilot claims its address but never steps (as a lockstep plant sees an autopilot left in real
    time): every tick missed, a non-zero exit and one line that says so."""
    import can

    from bus.n2k.node import N2kNode
    from firmware.node import DEFAULT_NAME

    bus = can.Bus(interface="virtual", channel="mute-ap", receive_own_messages=False)
    import threading

    stop = threading.Event()
    node = N2kNode(bus, DEFAULT_NAME, 20)

    def serve() -> None:
        node.start()
        while not stop.is_set():
            node.poll(0.02)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        rc = plant_main(["run", "--can", "virtual:mute-ap", "--nmea", "none", "--model", "paper", "--clock",
                         "lockstep", "--duration", "0.3", "--answer-timeout", "0.05",
                         "--wait-autopilot", "20"])
    finally:
        stop.set()
        t.join(5)
        bus.shutdown()
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "answered none of the 3 ticks" in err[0], err

