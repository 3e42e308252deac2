"""The stand in one process with the C node as its autopilot (`StandConfig.autopilot = "c"`, `stand run
--autopilot c`): firmware/c/app on the host board through ctypes, on the autopilot's handle of the
in-process bus, on either wiring (the default: heading and speed as NMEA 0183 on the in-process line port,
the node's second UART). Every frame is still encoded and decoded (by the C node's own codec), so the bus
log is the Python node's, byte for byte: boot and claims, orders, status, a panel command saved to the
settings file, a power cycle, a gyro dropout; the NMEA 0183 log too, but for the Python node's own
sentences (HTD, TXT, ALR: the C node sends none)."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import pytest

from bus.logfiles import read_log_text
from firmware.settings import DEFAULTS, FileEeprom, SettingsStore
from stand.rig import Stand, StandConfig, StandError

pytestmark = pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None,
                                reason="needs make and gcc (the C node's host library)")


#: what only the Python node writes on NMEA 0183 (talker AG: HTD, TXT, ALR), and the stand's process id
_NODE_0183 = re.compile(r"^\([0-9.]+\) \S+ \$AG[A-Z]{3},.*\n", re.M)
_STAND_ID = re.compile(r"stand-\d+-\d+-")


def _run(run_dir: Path, autopilot: str, settings: Path, wiring: str = "n2k"
         ) -> tuple[str, list[tuple[float, float]], bytes, str]:
    run_dir.mkdir(parents=True)
    path = run_dir / "settings.eeprom"
    shutil.copyfile(settings, path)
    s = Stand(StandConfig(plant="container", wiring=wiring, seed=11, sea=4, run_dir=run_dir, logs="plain",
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
    nmea = _STAND_ID.sub("stand-ID-", read_log_text(run_dir / "nmea0183.log"))
    return read_log_text(run_dir / "candump.log"), trace, path.read_bytes(), nmea


@pytest.mark.parametrize("wiring", ["n2k", "n0183"])
def test_in_process_c_node_writes_the_python_nodes_bus_log(tmp_path, wiring) -> None:
    settings = tmp_path / "settings.eeprom"
    SettingsStore(FileEeprom(settings)).save(DEFAULTS.with_changes(bank="linearized", gear_rate=25))
    log_py, trace_py, nv_py, nmea_py = _run(tmp_path / "py", "node", settings, wiring)
    log_c, trace_c, nv_c, nmea_c = _run(tmp_path / "c", "c", settings, wiring)
    assert len(log_py.splitlines()) > 3000
    assert log_c == log_py  # every frame of every node, byte for byte, in the same order
    assert trace_c == trace_py
    assert nv_c == nv_py != settings.read_bytes()  # the rudder limit saved, the same bytes
    assert max(abs(o) for o, _ in trace_c) > math.radians(2.0)
    # the NMEA 0183 log: the plant's sentences the same; the Python node's own (HTD, TXT, ALR) only there
    assert _NODE_0183.sub("", nmea_py) == nmea_c
    assert "$AG" not in nmea_c
    if wiring == "n0183":  # the sensors' sentences are what the C node steered on
        assert nmea_c.count("$HEHDT") > 500 and nmea_c.count("$VWVHW") > 50
        assert {m[3:6] for m in re.findall(r"\$AG[A-Z]{3}", nmea_py)} == {"HTD", "TXT", "ALR"}


@pytest.mark.parametrize("change,word", [({"wiring": "n0183", "can": "zenoh:tcp/127.0.0.1:0"}, "NMEA 2000"),
                                         ({"core": "twin"}, "core"), ({"panel_via": "n0183"}, "panel")])
def test_what_the_c_node_cannot_do_is_one_line(change, word) -> None:
    kw = {"plant": "container", "wiring": "n2k", "autopilot": "c", **change}
    with pytest.raises(StandError, match=word):
        Stand(StandConfig(**kw))


def _faulty_run(run_dir: Path, autopilot: str) -> tuple[str, list[int]]:
    """A bus fault on the autopilot's handle (loss, then delay and reordering) between calm stretches."""
    run_dir.mkdir(parents=True)
    s = Stand(StandConfig(plant="container", seed=3, sea=3, run_dir=run_dir, logs="plain",
                          autopilot=autopilot))
    batches = []
    try:
        s.panel.engage()
        s.tick()
        s.panel.set_heading(math.radians(25.0))
        for k in range(500):
            if k == 100:
                s.inject("bus", loss=0.3)
            if k == 160:
                s.clear("bus")
            if k == 250:
                s.inject("bus", delay=0.25, reorder=0.2)
            if k == 330:
                s.clear("bus")
            s.tick()
            batches.append(getattr(s.autopilot, "batches", 0))
    finally:
        s.close()
    return read_log_text(run_dir / "candump.log"), batches


def test_c_node_batches_its_frames_while_the_bus_is_idle_and_not_under_a_fault(tmp_path) -> None:
    """In process the C node's frames go in and out in one call each while its handle's fault section is
    idle (`CAppNode.batch`), through its board's driver frame by frame while a fault is set (the fault
    injector draws a random number per frame in the Python node's order): the bus log is the Python
    node's byte for byte either way."""
    log_py, _ = _faulty_run(tmp_path / "py", "node")
    log_c, batches = _faulty_run(tmp_path / "c", "c")
    assert log_c == log_py
    assert batches[99] >= 90  # batched before the fault
    assert batches[158] == batches[100]  # not one batch under the loss
    assert batches[245] - batches[170] >= 70  # batched again once it cleared
    assert batches[320] == batches[252]  # nor under the delay and reordering
    assert batches[-1] - batches[340] >= 150
