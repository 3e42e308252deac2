"""The console scripts' error messages (issue 14 items 1 and 2): one line, exit 2, and the line says what
is wrong and what would be right."""

from __future__ import annotations

import pytest

from firmware.cli import main as autopilot_main
from plant_emulator.cli import main as plant_main
from stand.cli import main as stand_main

MAINS = {"autopilot": autopilot_main, "ship-plant": plant_main, "stand": stand_main}


def run(script: str, argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = MAINS[script](argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err.strip()


def one_line_error(script: str, argv: list[str], capsys) -> str:
    rc, err = run(script, argv, capsys)
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"{script}") and "error" in err, err
    return err


# ---- item 1: tracebacks ---------------------------------------------------------------------------------
@pytest.mark.parametrize("argv,fragment", [
    (["closed-loop", "--duration", "-1"], "--duration"),
    (["closed-loop", "--duration", "0"], "--duration"),
    (["closed-loop", "--duration", "nan"], "--duration"),
    (["twin", "--hold", "-5"], "--hold"),
    (["twin", "--hold", "inf"], "--hold"),
])
def test_design_durations_are_checked(argv, fragment, capsys):
    err = one_line_error("autopilot", argv, capsys)
    assert fragment in err and "must be a number in (0, 86400] s" in err


@pytest.mark.parametrize("script,argv", [
    ("stand", ["crossing", "--quick", "--no-progress"]),
    ("stand", ["run", "zigzag", "--no-progress"]),
    ("autopilot", ["figures"]),
])
def test_out_folder_that_cannot_be_written(script, argv, capsys):
    """Refused before the run starts (a crossing does not sail for minutes first)."""
    out = "/proc/nosuch/out"
    err = one_line_error(script, [*argv, "--out", out] if script == "stand" else [*argv, out], capsys)
    assert out in err and "cannot write there" in err


def test_compare_out_folder_that_cannot_be_written(tmp_path, capsys):
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text("{}")
    err = one_line_error("stand", ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out",
                                   "/proc/nosuch/cmp"], capsys)
    assert "/proc/nosuch/cmp" in err and "cannot write there" in err


def test_out_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x")
    err = one_line_error("autopilot", ["figures", str(f)], capsys)
    assert "exists and is not a folder" in err


@pytest.mark.parametrize("argv", [
    ["run", "--address", "300", "--can", "virtual:e1", "--nmea", "local:e1"],
    ["run", "--unique", "-1", "--can", "virtual:e1", "--nmea", "local:e1"],
    ["run", "--ticks", "0", "--can", "virtual:e1", "--nmea", "local:e1"],
    ["run", "--idle-timeout", "nan", "--can", "virtual:e1", "--nmea", "local:e1"],
])
def test_autopilot_run_numbers(argv, capsys):
    one_line_error("autopilot", argv, capsys)


@pytest.mark.parametrize("argv", [
    ["run", "--wait-autopilot", "nan"],  # a lockstep plant waited for ever
    ["run", "--duration", "1e308"],
    ["run", "--ts", "1e308"],
    ["run", "--autopilot-name", "-1"],
    ["maneuver", "zigzag", "--change", "0"],
])
def test_plant_numbers(argv, capsys):
    one_line_error("ship-plant", argv, capsys)


@pytest.mark.parametrize("argv", [
    ["record", "--can", "virtual:e2", "--out", "x.log", "--duration", "nan"],  # recorded for ever
    ["sniff", "--can", "virtual:e2", "--duration", "nan"],
])
def test_nan_durations_of_the_tools(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line_error("stand", argv, capsys)


# ---- item 2: misleading errors ------------------------------------------------------------------------
def test_stand_bad_nmea_spec_names_the_nmea_option(capsys):
    err = one_line_error("stand", ["crossing", "--quick", "--nmea", "nosuch:thing"], capsys)
    assert err.startswith("stand: error: --nmea nosuch:thing:") and "inproc" not in err.split(";")[0]
    assert "udp:HOST:PORT" in err and "local" in err


def test_stand_bad_can_spec_lists_the_specs(capsys):
    err = one_line_error("stand", ["crossing", "--quick", "--can", "nosuch:thing"], capsys)
    assert err.startswith("stand: error: --can nosuch:thing:")
    assert "crossing.toml" not in err and "ValueError" not in err
    assert "socketcan:CHANNEL" in err and "zenoh[:ENDPOINT]" in err and "inproc" in err


def test_stand_real_nmea_with_an_in_process_can_bus_says_so(capsys):
    err = one_line_error("stand", ["run", "zigzag", "--nmea", "udp:127.0.0.1:10110"], capsys)
    assert "--nmea udp:127.0.0.1:10110" in err and "--can zenoh" in err and "unknown CAN" not in err


def test_bad_spec_in_a_scenario_file_names_the_file_and_key(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text('name = "s"\nduration = "00:00:01"\n[bus]\ncan = "pcan:1"\n', encoding="utf-8")
    err = one_line_error("stand", ["run", str(sc)], capsys)
    assert "s.toml: bus.can = 'pcan:1'" in err


def test_unknown_bank_lists_the_banks(capsys):
    err = one_line_error("autopilot", ["gains", "--bank", "nosuchbank"], capsys)
    assert "paper" in err and "linearized" in err and "FILE.toml" in err


def test_a_scenario_given_as_bank_says_it_is_not_a_bank(capsys):
    from stand.scenario import resolve

    err = one_line_error("autopilot", ["gains", "--bank", str(resolve("steps-1"))], capsys)
    assert "not a bank file" in err and "('u_nom')" not in err and "scenario" in err


def test_settings_of_a_missing_file_is_an_error(tmp_path, capsys):
    err = one_line_error("autopilot", ["settings", str(tmp_path / "nosuch.eeprom")], capsys)
    assert "no such settings file" in err


def test_sniff_an_empty_file_is_an_error(tmp_path, capsys):
    f = tmp_path / "empty.log"
    f.write_text("")
    err = one_line_error("stand", ["sniff", "--file", str(f)], capsys)
    assert "nothing to decode" in err
    g = tmp_path / "junk.log"
    g.write_text("hello\nworld\n")
    assert "2 unreadable lines" in one_line_error("stand", ["sniff", "--file", str(g)], capsys)


def test_sniff_refuses_a_pgn_out_of_range(tmp_path, capsys):
    f = tmp_path / "one.log"
    f.write_text("(1780271999.500000) vcan0 18EEFF0A#01000BFA00A050C0\n")
    err = one_line_error("stand", ["sniff", "--file", str(f), "--pgn", "999999"], capsys)
    assert "--pgn" in err and "131071" in err


class _NoCan(OSError):
    pass


@pytest.mark.parametrize("script,argv", [
    ("autopilot", ["run", "--can", "socketcan:vcan0", "--nmea", "local:nc"]),
    ("ship-plant", ["run", "--can", "socketcan:vcan0", "--nmea", "none"]),
    ("stand", ["record", "--can", "socketcan:vcan0", "--out", "x.log"]),
])
def test_socketcan_on_a_kernel_without_can_points_to_run_vcan(script, argv, capsys, monkeypatch, tmp_path):
    """As on this machine's kernel (no AF_CAN); simulated, so that the test says the same on a host with
    vcan."""
    import errno

    import can

    def no_af_can(*a, **k):
        raise can.CanInitializationError("cannot open socketcan channel vcan0: [Errno 97] Address family "
                                         "not supported by protocol") from OSError(errno.EAFNOSUPPORT, "x")

    monkeypatch.setattr(can, "Bus", no_af_can)
    monkeypatch.chdir(tmp_path)
    err = one_line_error(script, argv, capsys)
    assert "no SocketCAN" in err and "hil_tests/run-vcan" in err


def test_nmea_none_is_accepted_by_both_nodes(capsys):
    rc, err = run("autopilot", ["run", "--can", "virtual:nn", "--nmea", "none", "--heading-from", "n2k",
                                "--speed-from", "n2k", "--ticks", "1"], capsys)
    assert rc == 0, err
    err = one_line_error("autopilot", ["run", "--can", "virtual:nn", "--nmea", "none", "--ticks", "1"],
                         capsys)
    assert "--heading-from n0183" in err and "needs an NMEA 0183 port" in err
