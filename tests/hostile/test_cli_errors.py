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


# ---- item 1: tracebacks -------------------------------------------------------------------------------------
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
