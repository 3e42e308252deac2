"""More faults on the host (issue 6, section 3): plant restart mid-run, kill -9 of the autopilot while it
writes its settings, and part of the fault matrix over Zenoh with the autopilot in its own process.

Same checks as tests/hostile/test_hostile_faults.py: the rudder order within the limit at every tick, the
expected alarm while the fault lasts, recovery once it clears, the run's logs covering the whole run.
"""

from __future__ import annotations

import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bus.logfiles import read_log_text
from firmware.core import io as core_io
from firmware.settings import DEFAULTS, FileEeprom, SettingsStore
from hil_tests.candump_log import read_frames
from plant_emulator.node import PlantNode
from stand.rig import Stand, StandConfig
from tests.hostile.test_hostile_faults import HL, LIMIT, SF, SL, TS, _run_checked
from tests.hostile.zenoh_stand import engage, zenoh_stand

REPO = Path(__file__).resolve().parents[2]


def _heading_err(s: Stand, target: float) -> float:
    return abs((s.plant.state.heading - target + math.pi) % (2 * math.pi) - math.pi)


# ---- 1. plant restart mid-run ------------------------------------------------------------------------------
def _plant_down_tick(s: Stand) -> float | None:
    """One tick with the plant's devices down (rebooting): no sensor frame or sentence, the gear takes no
    order (it holds the rudder where it was), the ship's physics go on. The lockstep time (126992 each tick)
    keeps coming: in lockstep the stand's clock is the time master; without it the autopilot's simulated
    clock would stop and it could not notice anything. Returns the order the autopilot sent this tick."""
    pn = s.plant_node
    pn._send_time()
    assert s.autopilot is not None
    s.autopilot.service(0.0)
    s.panel.service(0.0)
    pn.dispatch(0.0)
    order = pn._new_order
    pn._new_order = None  # the gear controller is rebooting: the order is not taken
    pn.answered = True
    pn.advance()
    s._set_time(pn.sim_t)
    return order


def _plant_comes_back(s: Stand) -> PlantNode:
    """A fresh plant node: new N2kNodes (fresh address claims, SIDs from 0, counters from 0) on the same
    bus and NMEA port, the same ship (its physics never stopped), the stand's clock carried on."""
    old = s.plant_node
    new = PlantNode(s.plant, s.buses["plant"], s._ports[0], clock=s.clock, ts=s.config.ts,
                    heading_from="n0183", speed_from="n0183", answer_timeout=0.0, lockstep=True)
    new.k, new.sim_t = old.k, old.sim_t
    old.close()
    s.plant_node = new
    new.start()
    s._service_all()
    return new


def test_plant_restart_mid_run(tmp_path):
    s = Stand(StandConfig(plant="paper", ts=TS, seed=6, run_dir=tmp_path))
    orders: list[float] = []
    alarms: list[int] = []
    down_orders: list[float] = []
    outage_s = 20.0
    try:
        _run_checked(s, 1.0, orders, alarms)
        s.panel.engage()
        _run_checked(s, 2.0, orders, alarms)
        target = (s.plant.state.heading + math.radians(5.0)) % (2 * math.pi)
        s.panel.set_heading(target)
        _run_checked(s, 100.0, orders, alarms)
        assert s.snapshot()["mode"] == core_io.MODE_AUTO
        old_addr = s.plant_node.autopilot_address()
        during: list[int] = []
        for _ in range(int(outage_s / TS)):
            o = _plant_down_tick(s)
            if o is not None:
                assert abs(o) <= LIMIT + 1e-4, f"order {math.degrees(o):.2f} deg beyond the limit"
                down_orders.append(o)
            during.append(s.snapshot()["alarms"] or 0)
        new = _plant_comes_back(s)
        for _ in range(10):  # the fresh devices hold their claims 250 ms, then the gear asks who is who
            _run_checked(s, TS, orders, alarms, rate_check=False)
            if new.autopilot_address() is not None:
                break
            new.request_claims()
        assert new.autopilot_address() == old_addr  # the new gear found the autopilot again
        _run_checked(s, 5.0, orders, alarms, rate_check=False)  # the order steps back from midships
        s.panel.ack()
        _run_checked(s, 80.0, orders, alarms)
        snap = s.snapshot()
        counters = s.counters()
    finally:
        s.close()
    assert down_orders, "the autopilot sent no order while the plant was down"
    assert any(a & HL for a in during), "heading-lost never raised during the plant outage"
    assert any(a & SL for a in during), "speed-log-lost never raised during a 20 s plant outage"
    assert abs(down_orders[-1]) <= math.radians(0.1), f"not midships: {math.degrees(down_orders[-1]):.2f}"
    assert not (snap["alarms"] or 0) & (HL | SL | SF), f"alarm not cleared: {snap['alarms']}"
    assert snap["mode"] == core_io.MODE_AUTO
    err = _heading_err(s, target)
    assert err <= math.radians(1.5), f"heading {math.degrees(err):.2f} deg off after recovery"
    assert counters["plant"]["orders"] >= 150 and counters["plant"]["missed_ticks"] <= 2
    frames = read_frames(tmp_path / "candump.log")
    total = 3.0 + 100.0 + outage_s + 85.0
    assert frames and frames[-1].t >= frames[0].t + total - 1.0, "candump.log does not cover the run"
    # no frame gap longer than the outage (the time master and the autopilot went on talking)
    ts = [f.t for f in frames]
    assert max(b - a for a, b in zip(ts, ts[1:], strict=False)) <= 1.0
    nmea = read_log_text(tmp_path / "nmea0183.log").splitlines()
    assert len(nmea) > 100 and any("HDT" in line for line in nmea[-20:])


# ---- 2. kill -9 of the autopilot while it writes its settings --------------------------------------------
_WRITER = """
import os, sys
from firmware.settings import FileEeprom, SettingsStore, DEFAULTS

class ByteEeprom(FileEeprom):
    # a byte per write, as a real EEPROM takes them: a kill lands inside a slot about half the time (no
    # fsync: a process kill does not lose the page cache)
    def write(self, offset, data):
        if not self.path.exists() or self.path.stat().st_size < self.size:
            FileEeprom.write(self, 0, self.read(0, self.size))
        fd = os.open(self.path, os.O_WRONLY)
        try:
            for i, b in enumerate(data):
                os.pwrite(fd, bytes([b]), offset + i)
        finally:
            os.close(fd)

eeprom = FileEeprom(sys.argv[1]) if sys.argv[3] == "file" else ByteEeprom(sys.argv[1])
store = SettingsStore(eeprom)
store.load()
base = int(sys.argv[2])
i = 0
while True:
    v = base + i % 1000
    store.save(DEFAULTS.with_changes(rudder_limit=v, off_heading_limit=2 * v, dwell=v % 600))
    if i == 0:
        print("saved", flush=True)
    i += 1
"""


@pytest.mark.parametrize("eeprom", ["file", "bytewise"])
def test_kill9_while_saving_settings_leaves_a_valid_slot(eeprom, tmp_path):
    path = tmp_path / "settings.bin"
    rng = random.Random(20261213)
    torn = 0
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for n in range(20):
        base = 1000 + 1000 * n
        p = subprocess.Popen([sys.executable, "-c", _WRITER, str(path), str(base), eeprom],
                             stdout=subprocess.PIPE, env=env, cwd=REPO)
        try:
            assert p.stdout is not None
            line = p.stdout.readline()  # blocks until the first save is in (or the child died)
            assert line.strip() == b"saved", line
            time.sleep(rng.uniform(0.0, 0.05))
            p.send_signal(signal.SIGKILL)
            p.wait(timeout=10)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
        assert p.returncode == -signal.SIGKILL
        res = SettingsStore(FileEeprom(path)).load()
        assert not res.corrupt and res.slot in (0, 1) and res.valid_slots >= 1, (n, res)
        torn += res.valid_slots == 1
        got = res.settings
        assert got != DEFAULTS
        v = got.rudder_limit
        # one of the values this child wrote (its first save is in), whole: every field of the same save
        assert base <= v < base + 1000, (n, got)
        assert got == DEFAULTS.with_changes(rudder_limit=v, off_heading_limit=2 * v, dwell=v % 600), got
    if eeprom == "bytewise":
        # the kill did land inside a save (one slot torn, the other one loaded); measured: 8-11 of 20
        assert torn >= 1, "no kill landed inside a save: the test did not test a torn slot"


def _zenoh_stand(tmp_path: Path, seed: int, **kw) -> Stand:
    return zenoh_stand(tmp_path, seed, **kw)


def _engage(s: Stand, orders: list[float], alarms: list[int]) -> None:
    engage(s, orders, alarms)


def test_autopilot_kill9_after_saving_boots_standby_with_the_persisted_settings(tmp_path):
    settings = tmp_path / "settings.bin"
    new_limit = math.radians(15.0)
    orders: list[float] = []
    alarms: list[int] = []
    s = _zenoh_stand(tmp_path / "a", 7, settings_file=str(settings))
    try:
        assert s.autopilot is None and "--settings" in s.autopilot_cmd
        _engage(s, orders, alarms)
        s.panel.set_rudder_limit(new_limit)
        _run_checked(s, 3.0, orders, alarms)
        st = s.panel.status
        assert st["rudder_limit"] is not None and abs(st["rudder_limit"] - new_limit) < 1e-3, st
        # the autopilot saved it (the file holds the new limit), then dies without a chance to clean up
        assert SettingsStore(FileEeprom(settings)).load().settings.rudder_limit == round(new_limit * 1e4)
        proc = s._procs[0]
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        assert proc.returncode == -signal.SIGKILL
    finally:
        s.close()
    orders2: list[float] = []
    alarms2: list[int] = []
    s2 = _zenoh_stand(tmp_path / "b", 8, settings_file=str(settings))
    try:
        _run_checked(s2, 3.0, orders2, alarms2)
        snap = s2.snapshot()
        st = s2.panel.status
    finally:
        s2.close()
    assert snap["mode"] == core_io.MODE_STANDBY, snap
    assert st["rudder_limit"] is not None and abs(st["rudder_limit"] - new_limit) < 1e-3, st
    assert not ((snap["alarms"] or 0) | (snap["alarms_unacked"] or 0)) & core_io.ALARM_SETTINGS_CORRUPT
