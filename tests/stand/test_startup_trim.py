"""Start-up and the end of a run trimmed (issue 17): `stand run` imports only its own subcommand (not the
console's textual), the firmware design no scipy.signal, and a chart over open sea does not load
global-land-mask's 1 km raster (the land index says there is no land to draw)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from stand import plots


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True, timeout=120).stdout
    return set(out.split())


def test_stand_run_imports_only_what_a_run_needs():
    mods = _modules_after("from stand import cli\ncli.build_parser(['run', 'x.toml'])\n"
                          "import stand.drive, stand.rig, firmware.design.config")
    assert "stand.scenario_cmd" in mods and "firmware.design.discretise" in mods
    assert not {"textual", "stand.console", "scipy.signal", "global_land_mask"} & mods


def test_the_whole_parser_still_has_every_subcommand():
    from stand import cli

    p = cli.build_parser()
    sub = next(a for a in p._actions if a.dest == "command" or getattr(a, "choices", None))
    assert set(cli.SUBCOMMANDS) <= set(sub.choices)  # type: ignore[arg-type]


@pytest.mark.parametrize(("box", "land"), [
    ((37.8, 38.2, 4.8, 5.3), False),  # the shipped scenarios' open sea, between the Balearics and Algeria
    ((30.0, 31.0, -40.0, -39.0), False),  # mid-Atlantic
    ((41.30, 41.40, 2.10, 2.20), True),  # Barcelona
    ((35.60, 35.80, -0.70, -0.50), True),  # Oran
    ((43.05, 43.15, 9.80, 9.85), True),  # off La Spezia: the cell holds the coast
])
def test_land_index(box, land):
    assert plots.land_near(*box) is land


def test_a_chart_over_open_sea_does_not_load_the_raster(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "global_land_mask", None)  # importing it would fail
    cols = {"lat": [38.0, 38.001, 38.002], "lon": [5.0, 5.001, 5.002]}
    plots.plot_track(cols, tmp_path / "track.png", chart=True)
    assert (tmp_path / "track.png").stat().st_size > 1000
    with pytest.raises(ImportError):
        plots.plot_track({"lat": [41.3, 41.35], "lon": [2.1, 2.15]}, tmp_path / "b.png", chart=True)
