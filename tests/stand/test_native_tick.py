"""The compiled frame path covers a stand tick's Python work beyond the codecs (issue 17 item 1): the
in-process bus, the fault section, the run folder's taps, the NMEA 0183 line framing, the HAL's inputs and
outputs, the plant node. Compiled or pure, a stand run writes the same logs byte for byte; the pure path is
chosen whichever module a process imports first."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bus import native

ROOT = Path(__file__).resolve().parents[2]

#: the Python modules a stand tick spends its time in (cProfile of `stand crossing --quick`, docs/stand.md)
TICK_MODULES = (
    "stand.inproc_bus",
    "stand.faultbus",
    "stand.taps",
    "bus.transports.nmea_ports.framing",
    "firmware.hal.n0183_in",
    "firmware.hal.inputs",
    "firmware.hal.outputs",
    "firmware.hal.n2k_in",
    "plant_emulator.node",
)

_RUN = r"""
import json, sys
from stand.rig import Stand, StandConfig
s = Stand(StandConfig(plant="container", run_dir=sys.argv[1], speed=7.0, heading=1.5, lat=38.0, lon=5.0,
                      sea=4, logs="plain"))
s.panel.engage()
for _ in range(20):
    s.tick()
s.panel.set_heading(1.9)
for _ in range(400):
    s.tick()
snap = s.snapshot()
s.close()
import stand.inproc_bus as m
print(json.dumps({"snap": snap, "compiled": not m.__file__.endswith(".py")}))
"""


def _env(pure: bool) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != native.PURE_ENV}
    if pure:
        env[native.PURE_ENV] = "1"
    return env


def test_the_tick_modules_are_in_the_compiled_frame_path() -> None:
    assert set(TICK_MODULES) <= set(native.MODULES)
    for m in TICK_MODULES:
        assert native.source(m).exists(), m


@pytest.mark.parametrize("first", ["stand.inproc_bus", "firmware.hal.n0183_in", "plant_emulator.node",
                                   "stand.taps"])
def test_pure_path_whatever_module_comes_first(first: str) -> None:
    """`STAND_PURE_PYTHON=1` runs the source even when the first import of the process is a compiled
    module outside `bus/` (its package imports `bus`, whose `__init__` selects before the module is found)."""
    out = subprocess.run([sys.executable, "-c", f"import {first} as m; print(m.__file__)"], cwd=ROOT,
                         env=_env(pure=True), capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip().endswith(".py"), out.stdout


def _nmea_log(folder: Path) -> str:
    # the in-process ports are named after the process id (local:stand-<pid>-<n>-...)
    return re.sub(r"stand-\d+-\d+", "stand-PID", (folder / "nmea0183.log").read_text())


def test_compiled_and_pure_stand_write_the_same_logs(tmp_path: Path) -> None:
    if not all(native.extensions(m) for m in native.MODULES) or native.stale():
        pytest.skip("the compiled frame path is not built (python -m bus.native_cli build)")
    got = {}
    for pure in (False, True):
        folder = tmp_path / ("pure" if pure else "compiled")
        out = subprocess.run([sys.executable, "-c", _RUN, str(folder)], cwd=ROOT, env=_env(pure),
                             capture_output=True, text=True, timeout=600, check=True)
        got[pure] = (json.loads(out.stdout.strip().splitlines()[-1]), folder)
    (c, cdir), (p, pdir) = got[False], got[True]
    assert c["compiled"] is True and p["compiled"] is False
    assert c["snap"] == p["snap"]
    assert (cdir / "candump.log").read_bytes() == (pdir / "candump.log").read_bytes()
    assert (cdir / "candump.log").stat().st_size > 100_000  # 420 ticks of frames
    assert _nmea_log(cdir) == _nmea_log(pdir)
