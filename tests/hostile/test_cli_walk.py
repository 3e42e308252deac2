"""Every option of every console script, with hostile values: exit 0 or 2, never a traceback, one line on 2.

The options come from the scripts' own argparse parsers (`autopilot`, `ship-plant`, `stand` and their
subcommands), so a new option is walked without touching this file. Each call is an in-process
`main(argv)` on top of a per-subcommand base that keeps the run tiny (a 1-tick autopilot, a 0.2 s plant, a
crossing at 1e-4 of its length, a 1-second scenario, a log of a few lines); values that would start a long
run are skipped below, each with its reason.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import signal
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from firmware import cli as autopilot_cli
from plant_emulator import cli as plant_cli
from stand import cli as stand_cli

FLOATS = ["-1", "0", "nan", "inf", "-inf", "1e308", "", "x"]
INTS = ["-1", "0", "99999999999999999999", "", "x", "1.5"]
CHOICE = ["nosuch", ""]

TINY_SCENARIO = """name = "tiny"
description = "a 1-second run for the option walk"
duration = "00:00:01"
seed = 1

[plant]
model = "paper"

[autopilot]
bank = "paper"

[initial]
lat = 38.0
lon = 5.0
heading_deg = 90
speed_m_s = 7.0

[[event]]
t = 0
action = "engage"
heading_deg = 90
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("walk")
    f = {"dir": root / "adir", "empty": root / "empty.txt", "garbage": root / "garbage.bin",
         "scenario": root / "tiny.toml", "log": root / "tiny.log", "missing": root / "no" / "such" / "file"}
    f["dir"].mkdir()
    f["empty"].write_bytes(b"")
    f["garbage"].write_bytes(bytes(range(256)) * 4)
    f["scenario"].write_text(TINY_SCENARIO, encoding="utf-8")
    f["log"].write_text("(1780271999.500000) vcan0 18EEFF0A#01000BFA00A050C0\n"
                        "(1780271999.600000) vcan0 09F1120A#00E803FF7FFF7FFD\n", encoding="ascii")
    return f


@pytest.fixture(scope="module")
def run_folders(files: dict[str, Path]) -> dict[str, Path]:
    """Two run folders of the tiny scenario, for `stand compare`."""
    root = files["dir"].parent
    rc, _, err = call(stand_cli.main, ["run", str(files["scenario"]), "--out", str(root / "run_a"),
                                       "--no-progress"])
    assert rc == 0, err
    shutil.copytree(root / "run_a", root / "run_b")
    return {**files, "run_a": root / "run_a", "run_b": root / "run_b"}


def texts(f: dict[str, Path]) -> list[str]:
    """Text values: empty, number-like, a bad spec, a missing path (inside the test's folder: as root,
    /nonexistent could be made), a path no one can write (/proc), a folder, an empty and a binary file."""
    return ["", "-1", "0", "nosuch:thing", str(f["missing"]), "/proc/nosuch/x", str(f["dir"]),
            str(f["empty"]), str(f["garbage"])]


def call(main: Callable[[list[str]], int], argv: list[str]) -> tuple[object, str, str]:
    """main(argv) in this process: (exit code or the exception's traceback, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc: object = main(argv)
            except SystemExit as e:
                rc = e.code
            except Exception:  # noqa: BLE001 - what the walk is looking for
                rc = "Traceback (in process):\n" + traceback.format_exc()
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
    return rc, out.getvalue(), err.getvalue()


def walk(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...],
                                                                                       argparse.Action,
                                                                                       argparse.ArgumentParser]]:
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield from walk(sub, (*path, name))
        elif not isinstance(a, argparse._HelpAction):
            yield path, a, parser


SCRIPTS = {
    "autopilot": (autopilot_cli.build_parser, autopilot_cli.main),
    "ship-plant": (lambda: plant_cli.build_parser(["run"]), plant_cli.main),
    "stand": (stand_cli.build_parser, stand_cli.main),
}

# the options (long name) that may replace part of the base, so that the option under test is not refused
# for a clash with the base rather than for its value
LIVE = {"--can", "--interface", "--channel", "--nmea", "--query-names"}


def base(script: str, path: tuple[str, ...], opt: str, f: dict[str, Path], tmp: Path) -> list[str]:
    """Options that keep the subcommand's run tiny (the option under test comes after and wins)."""
    key = " ".join((script, *path))
    if key in ("autopilot closed-loop",):
        return ["--duration", "5"]
    if key == "autopilot twin":
        return ["--hold", "1"]
    if key == "autopilot run":
        return ["--can", "virtual:walk-ap", "--nmea", "local:walk-ap", "--ticks", "1", "--duration", "0.2"]
    if key == "autopilot pil":  # the board's stub image for 0.2 s (QEMU starts and stops each time)
        return ["--can", "virtual:walk-pil", "--duration", "0.2", "--stub"]
    if key == "ship-plant steady":
        return [] if opt == "--speed" else ["--rpm", "70"]
    if key in ("ship-plant maneuver zigzag", "ship-plant maneuver turn"):
        return ["--h", "1"]
    if key == "ship-plant run":
        return ["--can", "virtual:walk-plant", "--nmea", "none", "--duration", "0.2",
                "--wait-autopilot", "0.1", "--no-autopilot"]
    if key == "stand crossing":
        return ["--duration-scale", "0.0001", "--leg", "1", "--out", str(tmp / "crossing"),
                "--no-progress"]
    if key == "stand run":
        return ["--out", str(tmp / "run"), "--no-progress"]
    if key == "stand compare":
        return ["--out", str(tmp / "compare")]
    if key == "stand campaign":  # the runs listed, never run (tests/stand/test_campaign_engine.py runs them)
        return ["--out", str(tmp / "campaign"), "--list"]
    if key == "stand console":
        return []
    if key == "stand sniff":
        if opt in LIVE:
            return ["--duration", "0.1"] + ([] if opt in ("--can", "--interface", "--channel") else
                                             ["--can", "virtual:walk-sniff"])
        return ["--file", str(f["log"])]
    if key == "stand record":
        return ["--can", "virtual:walk-rec", "--out", str(tmp / "rec.log"), "--duration", "0.1"]
    return []


def positionals(script: str, path: tuple[str, ...], f: dict[str, Path], tmp: Path) -> dict[str, str]:
    key = " ".join((script, *path))
    return {
        "autopilot figures": {"outdir": str(tmp / "figures")},
        "autopilot settings": {"file": str(f["empty"])},
        "autopilot export-c": {"outdir": str(tmp / "c")},
        "stand run": {"scenario": str(f["scenario"])},
        "stand campaign": {"campaign": "smoke"},
        "stand compare": {"run_a": str(f.get("run_a")), "run_b": str(f.get("run_b"))},
    }.get(key, {})


# (subcommand, option or positional, value) -> why it is not walked
SKIP = {
    ("autopilot figures", "--bank", "*"): "each accepted value draws every figure (5-15 s); "
                                          "the same option is walked on `autopilot gains`",
    ("autopilot figures", "--beta", "*"): "as --bank",
    ("autopilot figures", "--ts", "*"): "as --bank",
}


def skip_reason(key: str, name: str, value: str | None, f: dict[str, Path]) -> str | None:
    why = SKIP.get((key, name, value or "")) or SKIP.get((key, name, "*"))
    if why is None and key == "autopilot figures" and name == "outdir" and value not in (
            "/proc/nosuch/x", str(f["empty"]), str(f["garbage"])):
        why = "a folder that can be made: every figure is drawn (5-15 s); the refusals are walked"
    return why


# free text that is only shown (a label in a table and a plot legend): the text values that differ for it
FREE_TEXT = {"--label-a", "--label-b"}


def values(action: argparse.Action, f: dict[str, Path]) -> list[str | None]:
    if set(action.option_strings) & FREE_TEXT:
        return ["", "|a|b|\n$x^", "x" * 100]
    if action.nargs == 0:
        return [None]  # a flag: on its own
    if action.choices is not None:
        return CHOICE
    t = action.type
    if t is float or getattr(t, "kind", None) == "float":
        return FLOATS
    if t is int or getattr(t, "kind", None) == "int":
        return INTS
    vals = texts(f)
    if t is not None and t not in (str, Path):  # a parsing type of its own (specs, lists, hex numbers)
        vals = [*vals, *FLOATS[:6], "0x", "-0x1", "0xFFFFFFFFFFFFFFFFFFFF"]
    return vals


def cases(script: str) -> list[tuple[tuple[str, ...], argparse.Action]]:
    build, _ = SCRIPTS[script]
    return [(path, a) for path, a, _ in walk(build())]


def _long(action: argparse.Action) -> str:
    return max(action.option_strings, key=len)


@pytest.mark.parametrize("script", list(SCRIPTS))
def test_every_option_with_hostile_values(script, files, tmp_path, monkeypatch, request):
    if script == "stand":
        files = request.getfixturevalue("run_folders")
    monkeypatch.chdir(tmp_path)  # a hosted console or a default run folder lands here
    import stand.console

    monkeypatch.setattr(stand.console.ConsoleApp, "run", lambda self: None)  # a TUI: built, not shown
    import matplotlib.figure

    # the plots are drawn but not rendered (Agg rendering is most of a tiny run's time): an empty file
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, fname, *a, **k: Path(fname).write_bytes(b""))
    _, main = SCRIPTS[script]
    problems: list[str] = []
    n = 0
    for path, action in cases(script):
        key = " ".join((script, *path))
        name = _long(action) if action.option_strings else action.dest
        for value in values(action, files):
            if skip_reason(key, name, value, files):
                continue
            out_dir = tmp_path / f"c{n}"
            out_dir.mkdir()
            pos = positionals(script, path, files, out_dir)
            args = list(path)
            for dest, v in pos.items():
                args.append(value if (dest == action.dest and value is not None) else v)
            args += base(script, path, name, files, out_dir)
            if action.option_strings:
                args += [name] if value is None else [f"{name}={value}"]
            elif action.dest not in pos:
                args.append(value or "")
            n += 1
            rc, _, err = call(main, args)
            shown = f"{script} {' '.join(args)}"
            if isinstance(rc, str):
                problems.append(f"{shown}\n  {rc.strip().splitlines()[-1]}\n{rc}")
            elif rc not in (0, 2):
                problems.append(f"{shown}\n  exit {rc!r}: {err.strip()[-300:]}")
            elif "Traceback" in err:
                problems.append(f"{shown}\n  traceback on stderr: {err.strip()[-300:]}")
            elif rc == 2:
                lines = [ln for ln in err.strip().splitlines() if ln.strip()]
                if len(lines) != 1 or "error" not in lines[0]:
                    problems.append(f"{shown}\n  exit 2 without a one-line error: {lines!r}")
    assert n > 20
    assert not problems, f"{len(problems)} of {n} calls:\n" + "\n".join(
        p.split("\n")[0] + "\n" + p.split("\n")[1] for p in problems)
