"""The stand in one process with the C node as its autopilot (`StandConfig.autopilot = "c"`, `stand run
--autopilot c`): firmware/c/app on the host board through ctypes, on the autopilot's handle of the
in-process bus. Every frame is still encoded and decoded (by the C node's own codec), so the bus log is the
Python node's, byte for byte: boot and claims, orders, status, a panel command saved to the settings file, a
power cycle, a gyro dropout."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

from bus.logfiles import read_log_text
from firmware.settings import DEFAULTS, FileEeprom, SettingsStore
from stand.rig import Stand, StandConfig, StandError

pytestmark = pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None,
                                reason="needs make and gcc (the C node's host library)")


def _run(run_dir: Path, autopilot: str, settings: Path) -> tuple[str, list[tuple[float, float]], bytes]:
    run_dir.mkdir(parents=True)
    path = run_dir / "settings.eeprom"
    shutil.copyfile(settings, path)
    s = Stand(StandConfig(plant="container", wiring="n2k", seed=11, sea=4, run_dir=run_dir, logs="plain",
                          autopilot=autopilot, settings_file=str(path)))
    trace = []
    try:
        s.run(1.0)
        s.panel.engage()
        s.tick()
        s.panel.set_heading(math.radians(40.0))
        for k in range(600):
            if k == 200:
                s.panel.set_rudder_limit(math.radians(15.0))
            if k == 300:
                s.inject("gyro", mode="dropout")
            if k == 330:
                s.clear("gyro")
            if k == 400:
                s.restart()
            if k == 420:
                s.panel.engage()
            s.tick()
            snap = s.snapshot()
            trace.append((round(snap["rudder_order"] or 0.0, 7), round(snap["heading"], 7)))
        assert s.counters()["plant"]["missed_ticks"] <= 3  # the restart's claim (250 ms) only
    finally:
        s.close()
    return read_log_text(run_dir / "candump.log"), trace, path.read_bytes()


def test_in_process_c_node_writes_the_python_nodes_bus_log(tmp_path) -> None:
    settings = tmp_path / "settings.eeprom"
    SettingsStore(FileEeprom(settings)).save(DEFAULTS.with_changes(bank="linearized", gear_rate=25))
    log_py, trace_py, nv_py = _run(tmp_path / "py", "node", settings)
    log_c, trace_c, nv_c = _run(tmp_path / "c", "c", settings)
    assert len(log_py.splitlines()) > 4000
    assert log_c == log_py  # every frame of every node, byte for byte, in the same order
    assert trace_c == trace_py
    assert nv_c == nv_py != settings.read_bytes()  # the rudder limit saved, the same bytes
    assert max(abs(o) for o, _ in trace_c) > math.radians(2.0)


@pytest.mark.parametrize("change,word", [({"wiring": "n0183"}, "NMEA 2000"), ({"core": "twin"}, "core"),
                                         ({"panel_via": "n0183"}, "panel")])
def test_what_the_c_node_cannot_do_is_one_line(change, word) -> None:
    kw = {"plant": "container", "wiring": "n2k", "autopilot": "c", **change}
    with pytest.raises(StandError, match=word):
        Stand(StandConfig(**kw))
