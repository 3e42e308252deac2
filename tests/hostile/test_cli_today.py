"""What a new user hits in the commands and options that landed on 2026-12-25: `autopilot pil`, `stand
crossing --mode track` and the track scenarios, `autopilot identify`'s refusals, `python -m
firmware.hal.c_node`, `python -m firmware.c.fuzz` (firmware/c/run-fuzz) and the new bench scripts. Each
mistake: exit 2 and one line naming the problem, no traceback; missing tools simulated with PATH."""

from __future__ import annotations

import gzip
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from firmware.cli import main as autopilot_main
from stand.cli import main as stand_main

ROOT = Path(__file__).resolve().parents[2]
MAINS = {"autopilot": autopilot_main, "stand": stand_main}
TRACK = ROOT / "stand" / "scenarios" / "track-radius.toml"
#: a System Time 126992 from address 1 (what makes a candump log a lockstep stand run's)
TIME_LINE = "(1.000000) can0 0DF01001#FF00000000000000\n"


def run_main(script: str, argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        rc = MAINS[script](argv)
    except SystemExit as e:
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err.strip()


def one_line(rc: int, err: str, fragment: str) -> None:
    assert "Traceback" not in err, err
    assert rc == 2, (rc, err)
    assert len(err.splitlines()) == 1, err
    assert "error" in err and fragment in err, err


def run_proc(args: list[str], env: dict[str, str] | None = None,
             timeout: float = 600.0) -> subprocess.CompletedProcess[str]:
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run(args, cwd=ROOT, env=e, capture_output=True, text=True, timeout=timeout,
                          check=False)


@pytest.fixture
def logs(tmp_path: Path) -> dict[str, Path]:
    empty = tmp_path / "empty.log"
    empty.write_text("")
    corrupt = tmp_path / "corrupt.log"
    corrupt.write_text("garbage\n(1.0) can0 ZZZ#\n")
    badgz = tmp_path / "bad.log.gz"
    badgz.write_bytes(b"not gzip at all")
    torn = tmp_path / "torn.log.gz"
    torn.write_bytes(gzip.compress((TIME_LINE * 50).encode())[:-12])
    timed = tmp_path / "timed.log"
    timed.write_text(TIME_LINE)
    nologs = tmp_path / "nologs"
    nologs.mkdir()
    return {"empty": empty, "corrupt": corrupt, "badgz": badgz, "torn": torn, "timed": timed,
            "nologs": nologs}


# ---- autopilot pil ---------------------------------------------------------------------------------------
def test_pil_help(capsys):
    rc, out, _ = run_main("autopilot", ["pil", "--help"], capsys)
    assert rc == 0 and "--can" in out and "--stub" in out


@pytest.mark.parametrize("argv,fragment", [
    (["--ts", "nan"], "argument --ts"),  # was accepted (nan is no 0.1 "by more than 1e-9")
    (["--ts", "0.2"], "--ts 0.2"),
    (["--ts", "x"], "argument --ts"),
    (["--address", "300"], "argument --address"),
    (["--unique", "0x200000"], "argument --unique"),
    (["--nv-tear", "0"], "argument --nv-tear"),
    (["--duration", "-1"], "argument --duration"),
    (["--clock", "fast"], "argument --clock"),
    (["--accept-from", "bogus"], "bad --accept-from 'bogus'"),  # was passed on to the MCU
    (["--accept-from", "port:udp:x"], "--accept-from port:SPEC"),
    (["--image", "/nonexistent/autopilot.elf"], "/nonexistent/autopilot.elf: no such image"),
])
def test_pil_refuses_bad_options(argv, fragment, capsys):
    rc, out, err = run_main("autopilot", ["pil", "--can", "virtual:clicheck", *argv], capsys)
    one_line(rc, err, fragment)
    assert out == ""


def test_pil_refuses_an_image_that_is_no_elf(tmp_path, capsys):
    """Was `qemu-system-arm exited (-6): FPSCR: 00000000`."""
    image = tmp_path / "junk.elf"
    image.write_text("junk\n")
    rc, _, err = run_main("autopilot", ["pil", "--can", "virtual:clicheck", "--image", str(image), "--json"],
                          capsys)
    one_line(rc, err, f"{image}: not an ELF image")


def test_pil_refuses_a_settings_store_it_cannot_keep(tmp_path, capsys):
    """Were accepted: the MCU ran without its store (the settings lost at the next start)."""
    argv = ["pil", "--can", "virtual:clicheck", "--settings", str(tmp_path)]
    rc, _, err = run_main("autopilot", argv, capsys)
    one_line(rc, err, "is a folder")
    nodir = tmp_path / "no" / "store.bin"
    rc, _, err = run_main("autopilot", ["pil", "--can", "virtual:clicheck", "--settings", str(nodir)], capsys)
    one_line(rc, err, f"no folder {nodir.parent}")


def test_pil_without_qemu(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    rc, _, err = run_main("autopilot", ["pil", "--can", "virtual:clicheck", "--duration", "1"], capsys)
    one_line(rc, err, "qemu-system-arm not found: install the Debian package qemu-system-arm")


def test_pil_without_the_cross_compiler(tmp_path, monkeypatch, capsys):
    fake = tmp_path / "qemu-system-arm"  # QEMU there, arm-none-eabi-gcc not
    fake.write_text("#!/bin/sh\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    rc, _, err = run_main("autopilot", ["pil", "--stub", "--can", "virtual:clicheck"], capsys)
    one_line(rc, err, "arm-none-eabi-gcc not found: install the Debian package gcc-arm-none-eabi")


# ---- stand crossing --mode track, stand run with the track scenarios --------------------------------------
@pytest.mark.parametrize("argv,fragment", [
    (["--mode", "nav"], "argument --mode: invalid choice: 'nav'"),
    (["--mode", "track", "--plotter", "usb"], "argument --plotter: invalid choice: 'usb'"),
    (["--mode", "track", "--turn-radius", "10"], "--turn-radius must be in 50..30000 m, got 10"),
    (["--mode", "track", "--turn-radius", "nan"], "--turn-radius must be in 50..30000 m, got nan"),
    (["--mode", "track", "--turn-radius", "x"], "argument --turn-radius"),
    (["--plotter", "n2k"], "--plotter and --turn-radius are for --mode track"),
    (["--turn-radius", "500"], "--plotter and --turn-radius are for --mode track"),
    (["--mode", "track", "--quick", "--out", "/proc/nosuch/out"], "cannot write there"),
    (["--mode", "track", "--legs", "parallel", "--quick", "--out", "/proc/nosuch/out"], "cannot write there"),
    (["--mode", "track", "--nmea", "bogus:1", "--quick"], "--nmea bogus:1"),
])
def test_crossing_track_refusals(argv, fragment, capsys):
    rc, out, err = run_main("stand", ["crossing", "--no-progress", "--json", *argv], capsys)
    one_line(rc, err, fragment)
    assert out == ""


def test_track_scenarios_are_listed_and_a_missing_one_named(capsys):
    rc, out, _ = run_main("stand", ["run", "--help"], capsys)
    assert rc == 0 and "track-radius" in out and "track-sea4-current" in out
    rc, _, err = run_main("stand", ["run", "track-nosuch", "--no-progress"], capsys)
    one_line(rc, err, "track-nosuch: no such scenario file")


@pytest.mark.parametrize("old,new,fragment", [
    ('mode = "track"', 'mode = "nav"', "route.mode: must be one of heading, track (got 'nav')"),
    ("turn_radius_m = 1500", "turn_radius_m = 10", "route.turn_radius_m: must be >= 50"),
    ("turn_radius_m = 1500", "turn_radius_m = nan", "route.turn_radius_m: must be finite"),
    ("turn_radius_m = 1500", 'turn_radius_m = "big"', "route.turn_radius_m"),
    ("[sea]", '[bus]\nplotter = "usb"\n\n[sea]', "bus.plotter: must be one of n2k, n0183, both"),
    ("[sea]", '[bus]\nwiring = "nmea0183"\n\n[sea]', "bus.wiring"),
])
def test_track_scenario_file_mistakes(tmp_path, old, new, fragment, capsys):
    text = TRACK.read_text()
    assert old in text
    f = tmp_path / "bad-track.toml"
    f.write_text(text.replace(old, new, 1))
    rc, out, err = run_main("stand", ["run", str(f), "--no-progress", "--json", "--out", str(tmp_path / "o")],
                            capsys)
    one_line(rc, err, fragment)
    assert str(f) in err and out == ""


def test_stand_run_of_an_empty_or_binary_scenario(tmp_path, capsys):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    rc, _, err = run_main("stand", ["run", str(empty), "--no-progress"], capsys)
    one_line(rc, err, str(empty))
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x00\xff\xfe" * 10)
    rc, _, err = run_main("stand", ["run", str(binary), "--no-progress"], capsys)
    one_line(rc, err, str(binary))


# ---- autopilot identify ----------------------------------------------------------------------------------
@pytest.mark.parametrize("which,fragment", [
    ("missing", "no such log"),
    ("empty", "cannot identify"),
    ("corrupt", "cannot identify"),
    ("badgz", "cannot read the log"),
    ("torn", "cannot identify"),
    ("nologs", "no candump.log or candump.log.gz in it"),
])
def test_identify_refusals(logs, tmp_path, which, fragment, capsys):
    path = tmp_path / "missing.log" if which == "missing" else logs[which]
    rc, out, err = run_main("autopilot", ["identify", str(path), "--json"], capsys)
    one_line(rc, err, fragment)
    assert str(path) in err and out == ""


def test_identify_refuses_every_bad_log_on_one_line(logs, capsys):
    rc, _, err = run_main("autopilot", ["identify", str(logs["empty"]), str(logs["corrupt"])], capsys)
    one_line(rc, err, "cannot identify")
    assert str(logs["empty"]) in err and str(logs["corrupt"]) in err


def test_identify_bad_u_nom(logs, capsys):
    rc, _, err = run_main("autopilot", ["identify", str(logs["empty"]), "--u-nom", "nan"], capsys)
    one_line(rc, err, "argument --u-nom")


# ---- python -m firmware.hal.c_node -------------------------------------------------------------------------
C_NODE = [sys.executable, "-m", "firmware.hal.c_node"]


def test_c_node_help():
    r = run_proc([*C_NODE, "--help"])
    assert r.returncode == 0 and "candump" in r.stdout


@pytest.mark.parametrize("which,extra,fragment", [
    ("missing", [], "cannot read the log: No such file or directory"),
    ("nologs", [], "cannot read the log: Is a directory"),
    ("empty", [], "no System Time 126992 in the log"),  # was: 0 ticks, exit 0
    ("corrupt", ["--json"], "not a candump log: not a candump line: 'garbage'"),  # was a traceback
    ("badgz", [], "cannot read the log"),
    ("torn", [], "not a candump log"),
    ("timed", ["--accept-name", "zz"], "--accept-name 'zz': not a NAME"),
])
def test_c_node_refusals(logs, tmp_path, which, extra, fragment):
    path = tmp_path / "missing.log" if which == "missing" else logs[which]
    r = run_proc([*C_NODE, str(path), *extra])
    one_line(r.returncode, r.stderr.strip(), fragment)
    assert r.stderr.startswith("python -m firmware.hal.c_node: error:") and r.stdout == ""


def test_c_node_without_make(logs, tmp_path):
    """Was a traceback (FileNotFoundError: 'make'); a failed build was a RuntimeError of 2000 characters."""
    r = run_proc([*C_NODE, str(logs["timed"])], env={"PATH": str(tmp_path)})
    one_line(r.returncode, r.stderr.strip(), "cannot build the C node's host library")


# ---- firmware/c/run-fuzz, python -m firmware.c.fuzz ----------------------------------------------------
FUZZ = [sys.executable, "-m", "firmware.c.fuzz"]


def test_run_fuzz_help():
    r = run_proc(["bash", str(ROOT / "firmware" / "c" / "run-fuzz"), "--help"])
    assert r.returncode == 0 and "--seconds" in r.stdout and "--corpus" in r.stdout


@pytest.mark.parametrize("argv,fragment", [
    (["--seconds", "0"], "--seconds must be 1..604800"),
    (["--seconds", "1", "--json"], "clang not found (apt-get install clang"),
])
def test_fuzz_refusals_without_clang(tmp_path, argv, fragment):
    r = run_proc([*FUZZ, *argv], env={"PATH": str(tmp_path)})
    one_line(r.returncode, r.stderr.strip(), fragment)
    assert r.stderr.startswith("python -m firmware.c.fuzz: error:") and r.stdout == ""


def test_fuzz_bad_seconds():
    r = run_proc([*FUZZ, "--seconds", "x"])
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "argument --seconds: invalid int value: 'x'" in r.stderr.strip().splitlines()[-1]


# ---- the bench scripts of today ------------------------------------------------------------------------
BENCHES = ["bench_track", "bench_nav", "bench_identify", "bench_identify_spoilers", "bench_c_node"]


@pytest.mark.parametrize("name", BENCHES)
def test_bench_help(name):
    r = run_proc([sys.executable, f"bench/{name}.py", "--help"])
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage:") and "Traceback" not in r.stderr


@pytest.mark.parametrize("name,argv,fragment", [
    ("bench_track", ["--only", "nosuch", "--no-crossing"], "bench_track: error: --only: nosuch: no such"),
    ("bench_track", ["--crossing-scale", "0", "--only", "track-radius"], "--crossing-scale must be in"),
    ("bench_track", ["--crossing-scale", "nan"], "--crossing-scale must be in (0, 1]"),
    ("bench_nav", ["--radius", "-5"], "bench_nav: error: --speed must be"),
    ("bench_nav", ["--speed", "nan"], "bench_nav: error: --speed must be"),
    ("bench_identify", ["--scenarios", "nosuch"], "bench_identify: error: --scenarios: nosuch: no such"),
    ("bench_identify_spoilers", ["--only", "nosuch"], "--only nosuch: no such variant"),
    ("bench_identify_spoilers", ["--seeds", "x"], "--seeds 'x': comma-separated integers"),
])
def test_bench_refusals(tmp_path, name, argv, fragment):
    """Were tracebacks (ScenarioError, UsageError, KeyError, ValueError) or, for bench_nav, a run on a
    negative radius; refused before any run."""
    r = run_proc([sys.executable, f"bench/{name}.py", *argv, *(["--out", str(tmp_path)]
                                                               if name != "bench_nav" else [])], timeout=120)
    one_line(r.returncode, r.stderr.strip(), fragment)
    assert r.stdout == "" and not any(tmp_path.iterdir())


def test_bench_identify_table_only_json_is_one_object(tmp_path):
    """--json printed the markdown tables and then the JSON object on stdout."""
    r = run_proc([sys.executable, "bench/bench_identify_spoilers.py", "--table-only", "--only", "calm",
                  "--out", str(tmp_path), "--json"], timeout=300)
    assert r.returncode == 0, r.stderr[-400:]
    assert isinstance(json.loads(r.stdout), dict)


@pytest.mark.skipif(shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None,
                    reason="needs qemu-system-arm and arm-none-eabi-gcc")
def test_pil_gives_the_callers_signal_handlers_back(capsys):
    """main(argv) in-process (the CLI walk): SIGTERM stayed pil's own handler after the run, so a `timeout`
    around pytest could no longer stop it."""
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    argv = ["pil", "--stub", "--can", "virtual:clicheck", "--duration", "0.2"]
    rc, _, err = run_main("autopilot", argv, capsys)
    assert rc == 0, err
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before
