"""Help and setup (issue 14 item 11): every subcommand of every console script has a description, every
option a help text; the package metadata builds without a deprecation warning; the README's examples
carry what they need."""

from __future__ import annotations

import argparse
import re
import tomllib
from pathlib import Path

import pytest

from firmware import cli as autopilot_cli
from plant_emulator import cli as plant_cli
from stand import cli as stand_cli

ROOT = Path(__file__).resolve().parents[2]
PARSERS = {
    "autopilot": autopilot_cli.build_parser,
    "ship-plant": lambda: plant_cli.build_parser(["run"]),
    "stand": stand_cli.build_parser,
}


def subcommands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield (*path, name), sub
                yield from subcommands(sub, (*path, name))


@pytest.mark.parametrize("script", list(PARSERS))
def test_every_subcommand_has_a_description_and_every_option_a_help(script):
    missing = []
    for path, sub in subcommands(PARSERS[script]()):
        if not sub.description:
            missing.append(f"{script} {' '.join(path)}: no description")
        for a in sub._actions:
            if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if a.help == argparse.SUPPRESS:
                continue
            if not a.help:
                missing.append(f"{script} {' '.join(path)} {'/'.join(a.option_strings) or a.dest}: no help")
    assert not missing, "\n".join(missing)


def test_no_help_names_a_source_file():
    """`ship-plant run`'s description named plant_emulator/run_cli.py."""
    for script, build in PARSERS.items():
        for path, sub in subcommands(build()):
            assert not re.search(r"\w+/\w+\.py", sub.description or ""), (script, path)
        top = build()
        for a in top._actions:
            if isinstance(a, argparse._SubParsersAction):
                for choice in a._choices_actions:
                    assert not re.search(r"\w+/\w+\.py", choice.help or ""), (script, choice.dest)


def test_license_is_an_spdx_expression():
    """`license = { text = "MIT" }` made setuptools print a deprecation warning at every setup."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert meta["project"]["license"] == "MIT"
    req = [r for r in meta["build-system"]["requires"] if r.startswith("setuptools")]
    assert req and int(re.search(r">=(\d+)", req[0]).group(1)) >= 77  # SPDX strings: setuptools 77


def test_readme_timeline_example_lets_the_autopilot_take_the_panel_commands():
    """`--event 2:engage` is sent by the plant's bridge panel: the autopilot of the example accepts it."""
    from bus.devices.panel import PANEL_NAME

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text[text.index("--event 2:engage") - 600:text.index("--event 2:engage")]
    assert f"--accept-from name:0x{PANEL_NAME.value:016X}" in block


def test_readme_first_screen_says_what_the_first_command_costs():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    first = text[:text.index("scripts/setup && scripts/test")]
    assert "stand crossing --quick" in first
    assert re.search(r"about \d+ minutes", first) and re.search(r"\d+ (MB|GB)", first), first
