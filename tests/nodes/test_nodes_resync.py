"""The autopilot's lockstep resynchronisation (firmware/node.py `service` / `_await_marker`), and the core
selection (`step_fn`, `autopilot run --core`).

The bug: with duplicated, reordered or held-back System Time 126992 frames (and `$PSSTK` markers) from the
plant, the marker wait stayed one tick behind once the fault had cleared: `last_marker` had already moved on
to the newer tick, so every tick waited its whole marker timeout for a marker that had come and gone. Here
the plant's side is played by hand on a python-can `virtual` bus and a synchronous `local:` line port, so
that the order of every frame and line is exact.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import uuid
from functools import reduce
from operator import xor

import can
import pytest

from bus.n2k import ids
from bus.n2k.pgns import PGNS
from bus.transports.nmea_ports import open_line_port
from firmware.core import io as core_io
from firmware.hal.settings_file import SettingsFile
from firmware.node import PREFETCH_WAIT, AutopilotNode, build_config, build_design, make_step_fn

TIME_ID = ids.compose(3, 126992, 13)
DAY = 20_000
T0 = 1.0  # s: the autopilot's address claim (250 ms of its clock) is done by the first tick
#: the rig's marker wait (wall s), and what counts as no wait: half of it, far above a service round's own
#: wall time on a loaded machine (the tests tell a wait that runs out from none, never time a fast path)
MARKER_TIMEOUT_S = 2.0
NO_WAIT_S = 1.0


def nmea(body: str) -> str:
    return f"${body}*{reduce(xor, body.encode('ascii'), 0):02X}"


def time_frame(k: int) -> can.Message:
    t = T0 + 0.1 * k
    data = PGNS[126992].encode({"sid": k % 253, "source": 0, "date": DAY, "time": round(t * 1e4)})
    return can.Message(arbitration_id=TIME_ID, is_extended_id=True, data=data)


def stepped(r: Rig) -> float:
    """The simulated time of the autopilot's last step, s from the start of the day."""
    return r.ap._t_stepped - DAY * 86400.0


class Rig:
    def __init__(self, marker_timeout: float = MARKER_TIMEOUT_S, **kw) -> None:
        chan = f"resync-{uuid.uuid4().hex[:8]}"
        self.plant_bus = can.Bus(interface="virtual", channel=chan)
        self.ap_bus = can.Bus(interface="virtual", channel=chan)
        name = f"local:resync-{uuid.uuid4().hex[:8]}"
        self.plant_port = open_line_port(name)
        self.ap_port = open_line_port(name)
        cfg = build_config("linearized", None, 0.1, SettingsFile.defaults())
        self.ap = AutopilotNode(self.ap_bus, [self.ap_port], cfg, lockstep=True, wait_marker=True,
                                marker_timeout=marker_timeout, **kw)
        self.ap.start()

    def sentences(self, k: int) -> None:
        self.plant_port.write_line(nmea(f"HEHDT,{10.0 + 0.1 * k:.2f},T"))
        self.plant_port.write_line(nmea("HEROT,0.00,A"))
        self.plant_port.write_line(nmea("VWVHW,,T,,M,12.00,N,22.22,K"))

    def marker(self, k: int) -> None:
        self.plant_port.write_line(nmea(f"PSSTK,{k % 253}"))

    def tick(self, k: int) -> None:
        """A normal tick: sentences, 126992, marker (the plant's order)."""
        self.sentences(k)
        self.plant_bus.send(time_frame(k))
        self.marker(k)

    def service(self) -> tuple[int, float]:
        t = time.monotonic()
        n = self.ap.service(0.0)
        return n, time.monotonic() - t

    def answers(self) -> int:
        n = 0
        while (m := self.plant_bus.recv(0.0)) is not None:
            if (m.arbitration_id >> 8) & 0x3FFFF == 127245 and m.arbitration_id & 0xFF == self.ap.n2k.address:
                n += 1
        return n

    def close(self) -> None:
        for p in (self.plant_port, self.ap_port):
            p.close()
        self.plant_bus.shutdown()
        self.ap_bus.shutdown()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_normal_ticks_one_step_each_no_wait(rig):
    for k in range(5):
        rig.tick(k)
        assert rig.service()[0] == 1
        assert rig.answers() == 1
    assert rig.ap.marker_waits_failed == 0
    assert stepped(rig) == pytest.approx(T0 + 0.4)


def test_lockstep_loop_reads_the_sensor_port_before_the_can_bus(rig):
    """`run_lockstep` with the marker wait takes the tick's sentences and marker off the NMEA 0183 port
    first (they travel the quicker link), so the 126992 finds its marker in and the step goes at once."""
    calls: list[tuple[float, int]] = []
    real = rig.ap_port.wait_lines

    def wait_lines(timeout: float) -> list[str]:
        lines = real(timeout)
        calls.append((timeout, len(lines)))
        return lines

    rig.ap_port.wait_lines = wait_lines
    rig.tick(0)  # the first tick: no marker seen yet, no prefetch
    rig.ap.run_lockstep(5.0, 1, lambda: False)
    assert rig.ap.ticks == 1 and calls == [] and rig.answers() == 1
    rig.sentences(1)
    rig.marker(1)
    rig.plant_bus.send(time_frame(1))
    rig.ap.run_lockstep(5.0, 2, lambda: False)
    assert rig.ap.ticks == 2 and rig.ap.marker_waits_failed == 0
    assert calls[0] == (PREFETCH_WAIT, 4)  # HDT, ROT, VHW and the marker, read before the CAN bus
    assert rig.ap.latch.counters()["accepted"].get("heading", 0) >= 2, rig.ap.latch.counters()
    assert rig.answers() == 1


def test_prefetch_stops_when_markers_stop_coming():
    r = Rig(marker_timeout=0.05)
    try:
        r.tick(0)
        assert r.service()[0] == 1 and r.ap._markers_coming
        r.sentences(1)
        r.plant_bus.send(time_frame(1))  # no marker: the wait runs out, the step goes ahead
        assert r.service()[0] == 1
        assert r.ap.marker_waits_failed == 1 and not r.ap._markers_coming
    finally:
        r.close()


def test_held_back_time_frame_does_not_leave_the_autopilot_a_tick_behind(rig):
    """The hostile test's finding, frame for frame: 126992(5) is held back past the plant's timeout; it
    arrives after tick 6's marker. Before the fix the node waited the full marker timeout for marker 5
    (gone), stepped on the stale tick and answered it, and so on at every tick."""
    for k in range(5):
        rig.tick(k)
        assert rig.service()[0] == 1
    rig.answers()
    # tick 5: its System Time is held back; the plant times out (no answer)
    rig.sentences(5)
    rig.marker(5)
    assert rig.service()[0] == 0
    assert rig.answers() == 0
    # tick 6: the late 126992(5) is released before tick 6's System Time, after tick 6's marker
    rig.sentences(6)
    rig.marker(6)
    rig.plant_bus.send(time_frame(5))
    n, wall = rig.service()
    assert n == 0, "stepped on a tick the plant has given up"
    assert wall < NO_WAIT_S, f"waited {wall:.2f} s for a marker that had come and gone"
    assert rig.answers() == 0
    rig.plant_bus.send(time_frame(6))
    assert rig.service()[0] == 1
    assert rig.answers() == 1
    assert stepped(rig) == pytest.approx(T0 + 0.6)
    # back in step at once: every following tick one step, one answer, no wait
    t = time.monotonic()
    for k in range(7, 20):
        rig.tick(k)
        assert rig.service()[0] == 1
        assert rig.answers() == 1
        assert stepped(rig) == pytest.approx(T0 + 0.1 * k)
    assert time.monotonic() - t < 13 * NO_WAIT_S  # a marker wait at every tick: 13 s
    assert rig.ap.marker_waits_failed == 0
    assert rig.ap.latch.counters()["dropped"].get("time.superseded") == 1


def test_duplicated_and_reordered_time_frames_and_markers(rig):
    for k in range(3):
        rig.tick(k)
        assert rig.service()[0] == 1
    rig.answers()
    # a duplicate of 126992(2) (and of its marker) after the tick: dropped, not stepped on, no wait
    rig.plant_bus.send(time_frame(2))
    rig.marker(2)
    n, wall = rig.service()
    assert n == 0 and wall < NO_WAIT_S
    # tick 3, with a late duplicate of marker 2 after marker 3 (which hid marker 3 from `last_marker`)
    rig.sentences(3)
    rig.plant_bus.send(time_frame(3))
    rig.marker(3)
    rig.marker(2)
    n, wall = rig.service()
    assert n == 1 and wall < NO_WAIT_S
    # two System Times in one batch (the plant gave up tick 4): only the newest is stepped on
    rig.sentences(4)
    rig.plant_bus.send(time_frame(4))
    rig.marker(4)
    rig.sentences(5)
    rig.plant_bus.send(time_frame(5))
    rig.marker(5)
    n, wall = rig.service()
    assert n == 1 and wall < NO_WAIT_S
    assert stepped(rig) == pytest.approx(T0 + 0.5)
    # reordered: 126992(4) again after tick 5: older than the last step, dropped
    rig.plant_bus.send(time_frame(4))
    assert rig.service()[0] == 0
    for k in range(6, 12):
        rig.tick(k)
        assert rig.service()[0] == 1
    assert rig.answers() == 1 + 1 + 6  # tick 3, the newest of ticks 4-5, ticks 6-11
    assert rig.ap.marker_waits_failed == 0
    dropped = rig.ap.latch.counters()["dropped"]
    assert dropped.get("time.stale") == 2 and dropped.get("time.superseded") == 1


def test_a_missing_marker_still_times_out_and_steps():
    r = Rig(marker_timeout=0.1)
    try:
        r.tick(0)
        assert r.service()[0] == 1
        r.sentences(1)
        r.plant_bus.send(time_frame(1))  # its marker lost
        n, wall = r.service()
        assert n == 1 and wall >= 0.1
        assert r.ap.marker_waits_failed == 1
    finally:
        r.close()


def test_a_plant_restarted_from_time_zero_is_followed():
    """A System Time far older than the last one (beyond the stale window) is a new time master."""
    r = Rig()
    try:
        for k in range(40, 45):
            r.tick(k)
            assert r.service()[0] == 1
        r.tick(0)
        assert r.service()[0] == 1
        assert stepped(r) == pytest.approx(T0)
    finally:
        r.close()


# ---- core selection --------------------------------------------------------------------------------------
def test_step_fn_replaces_the_core():
    calls = []

    def stub(cfg, st, inp, out):
        calls.append(inp.heading)
        out.rudder_order_valid = 1
        out.rudder_order = 1234

    r = Rig(step_fn=stub, core="twin")
    try:
        for k in range(3):
            r.tick(k)
            assert r.service()[0] == 1
        assert len(calls) == 3
        frames = []
        while (m := r.plant_bus.recv(0.0)) is not None:
            if (m.arbitration_id >> 8) & 0x3FFFF == 127245:
                frames.append(PGNS[127245].decode(bytes(m.data)))
        assert frames and all(f["angleOrder"] == 1234 for f in frames)
        assert r.ap.summary()["core"] == "twin"
    finally:
        r.close()


def test_default_core_is_the_fixed_one():
    r = Rig()
    try:
        assert r.ap.step_fn is None and r.ap.summary()["core"] == "fixed"
    finally:
        r.close()


def test_make_step_fn_twin_steps_like_the_core_call():
    design = build_design("linearized", None, 0.1, SettingsFile.defaults())
    assert make_step_fn("fixed", design) is None and make_step_fn("python", design) is None
    step = make_step_fn("twin", design)
    cfg = design.config
    st, inp, out = core_io.State(), core_io.Inputs(), core_io.Outputs()
    from firmware.core.autopilot import reset

    reset(cfg, st, 0)
    step(cfg, st, inp, out)  # the same call as the core's step
    assert out.mode == core_io.MODE_STANDBY


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "firmware.cli", "run", *args], capture_output=True,
                          text=True, timeout=60)


@pytest.mark.parametrize(("core", "build"),
                         [("fixed", "c"), ("c", "c"), ("python", "python"), ("twin", "twin")])
def test_autopilot_run_core_option_in_the_json_summary(core, build):
    tag = uuid.uuid4().hex[:8]
    p = _run("--can", f"virtual:c{tag}", "--nmea", f"local:n{tag}", "--clock", "realtime",
             "--duration", "0.3", "--bank", "linearized", "--core", core, "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["core"] == build and s["ticks"] >= 1  # fixed (the default): the C build when it builds


def test_autopilot_run_bad_core_is_a_usage_error():
    p = _run("--core", "float")
    assert p.returncode == 2 and "Traceback" not in p.stderr
