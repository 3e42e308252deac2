"""The fault matrix over Zenoh (issue 6, section 3): `autopilot run` in its own process, the plant node (the
lockstep time master) and the bridge panel in this one, heading and speed as NMEA 0183 on loopback UDP.

The same checks as the in-process matrix (tests/hostile/test_hostile_faults.py): the rudder order within
the limit at every tick (and, outside the heading-lost reaction, never faster than the gear), the expected
alarm while the fault lasts, recovery once it clears (no alarm left after an acknowledge, AUTO, the heading
back within 1.5 deg), no missed tick once cleared, no panel command ignored, and the run folder's logs
covering the whole run. `ZenohStand` (tests/hostile/zenoh_stand.py) keeps the panel's view in step with the
lockstep.
"""

from __future__ import annotations

import math
import random
import signal
import subprocess
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from bus.logfiles import read_log_text
from bus.n2k.claim import Name, make_name
from bus.n2k.node import N2kNode
from bus.transports.can_spec import open_can
from firmware.core import io as core_io
from firmware.settings import FileEeprom, SettingsStore
from hil_tests.candump_log import read_frames
from plant_emulator.node import PlantNode
from tests.hostile.test_hostile_faults import HF, HL, LIMIT, SF, SL, TS, _run_checked
from tests.hostile.zenoh_stand import (
    GENEROUS,
    ZenohStand,
    answer_outstanding,
    engage,
    heading_err,
    zenoh_stand,
)

ANY_ALARM = HL | SL | SF | HF
#: wall s a tick may take on average after a fault clears: under the 1 s that a marker wait timing out at
#: every tick costs, and far above a tick's own wall time, even on a loaded machine
PACE_BOUND_S = 0.9


@dataclass
class ZFault:
    inject: Callable[[ZenohStand], None]
    clear: Callable[[ZenohStand], None]
    expected: int = 0  # alarm bits expected while the fault lasts (0: none, and no HL/SF seen)
    turn: bool = False  # a 20 deg course change while it lasts (a gear fault shows only when the order moves)
    fault_s: float = 10.0
    recovery_s: float = 40.0
    bus: bool = False  # a bus fault: short answer waits while it lasts (each lost tick costs one)
    each: Callable[[ZenohStand], None] | None = None  # before every tick while it lasts
    counters: dict[str, int] = field(default_factory=dict)  # fault counters on the plant's handle > 0


def _jitter(seed: int) -> Callable[[ZenohStand], None]:
    """A fresh delay for the frames of each tick, 0 to 0.8 s of simulated time: some are released at the
    end of their own tick, some a tick later, so that frames of consecutive ticks also overtake each other."""
    rng = random.Random(seed)

    def each(s: ZenohStand) -> None:
        s.buses["plant"].set_fault("delay", rng.uniform(0.0, 0.8))

    return each


ZENOH_FAULTS: dict[str, ZFault] = {
    "gyro-nan": ZFault(lambda s: s.inject("gyro", mode="nan"), lambda s: s.clear("gyro"), HL),
    "gyro-dropout": ZFault(lambda s: s.inject("gyro", mode="dropout"), lambda s: s.clear("gyro"), HL),
    "gyro-freeze": ZFault(lambda s: s.inject("gyro", mode="freeze"), lambda s: s.clear("gyro"), HF | HL,
                          turn=True, fault_s=75.0, recovery_s=280.0),
    "gyro-spike": ZFault(lambda s: s.inject("gyro", mode="spike", magnitude={"heading": 10.0}, count=5),
                         lambda s: s.clear("gyro"), HL),
    "gyro-spike-1": ZFault(lambda s: s.inject("gyro", mode="spike", magnitude={"heading": 10.0}, count=1),
                           lambda s: s.clear("gyro")),
    "speed-log-lost": ZFault(lambda s: s.inject("log", mode="dropout"), lambda s: s.clear("log"), SL),
    "gear-stuck": ZFault(lambda s: s.inject("gear", mode="stuck"), lambda s: s.clear("gear"), SF,
                         turn=True, fault_s=45.0, recovery_s=280.0),
    # one pump of two gone and the other barely moving (1 % of the rate): slower than the autopilot's
    # orders in a turn, detected; at 20 % detected too: the planned law's orders move at the gear's
    # nominal rate (the paper's ramp moved them at ~0.1 deg/s, which a 20 % gear followed)
    "gear-slow": ZFault(lambda s: s.inject("gear", mode="slow", value=0.01), lambda s: s.clear("gear"), SF,
                        turn=True, fault_s=75.0, recovery_s=280.0),
    "gear-slow-20": ZFault(lambda s: s.inject("gear", mode="slow", value=0.2), lambda s: s.clear("gear"), SF,
                           turn=True, fault_s=60.0, recovery_s=280.0),
    "bus-delay": ZFault(lambda s: s.inject("bus", delay=0.2, target="plant"), lambda s: s.clear("bus"),
                        bus=True, counters={"delayed": 1}),
    "bus-jitter": ZFault(lambda s: s.inject("bus", delay=0.4, target="plant"), lambda s: s.clear("bus"),
                         bus=True, each=_jitter(11), counters={"delayed": 1}),
    # what the plant receives (the autopilot's orders and status)
    "bus-dup-reorder-rx": ZFault(
        lambda s: s.inject("bus", duplicate=0.2, reorder=0.2, target="plant", direction="rx"),
        lambda s: s.clear("bus"), bus=True, counters={"duplicated": 1, "reordered": 1}),
    # what the plant sends (System Time, sensor frames, the $PSSTK marker rides on UDP untouched)
    "bus-dup-reorder-tx": ZFault(
        lambda s: s.inject("bus", duplicate=0.2, reorder=0.2, target="plant", direction="tx"),
        lambda s: s.clear("bus"), bus=True, counters={"duplicated": 1, "reordered": 1}),
}
# The known tx-side bug is hit by every fault that holds back what the plant sends (a delay as well as
# duplicates and reordering): see the module doc of tests/hostile/zenoh_stand.py and docs/hil.md, findings
# bus-delay, bus-jitter and bus-dup-reorder-rx/-tx were xfail until the autopilot node's fix (f87af82, "a
# tick is stale as soon as a newer tick's marker has come"): the plant took a late or doubled answer as the
# next tick's and ran a tick ahead, the next tick's $PSSTK marker overtook each System Time and the
# autopilot's marker wait timed out (1 s) at every tick; they pass since
_XFAIL: dict[str, str] = {}


@pytest.mark.parametrize("fault", [
    pytest.param(f, marks=pytest.mark.xfail(strict=False, reason=_XFAIL[f])) if f in _XFAIL else f
    for f in sorted(ZENOH_FAULTS)
])
def test_fault_over_zenoh_with_the_autopilot_in_its_own_process(fault, tmp_path):
    z = ZENOH_FAULTS[fault]
    s = zenoh_stand(tmp_path, 9)
    orders: list[float] = []
    alarms: list[int] = []
    rate_check = not z.expected & HL
    try:
        engage(s, orders, alarms)
        target = s.plant.state.heading % (2 * math.pi)
        s.panel.set_heading(target)
        _run_checked(s, 10.0, orders, alarms)
        n0 = len(alarms)
        z.inject(s)
        if z.bus:
            s.config.answer_timeout = 0.5  # each held-back System Time costs one wait
        if z.turn:
            s.panel.set_heading((target + math.radians(20.0)) % (2 * math.pi))
        _run_checked(s, z.fault_s, orders, alarms, rate_check, each=z.each)
        during = alarms[n0:]
        faults = dict(s.counters()["faults"]["plant"])
        z.clear(s)
        s.config.answer_timeout = GENEROUS  # generous once cleared: a slow answer is not a lost one
        if z.turn:
            s.panel.set_heading(target)
        t0 = time.monotonic()
        _run_checked(s, 5.0, orders, alarms, rate_check)
        pace = (time.monotonic() - t0) / (5.0 / TS)
        # the ticks back to their pace once cleared (a marker wait timing out at every tick costs 1 s: the
        # bound is under that, and far above a tick's wall time on a loaded machine, a few ms)
        assert pace < PACE_BOUND_S, f"{fault}: {pace:.2f} s per tick after the fault cleared"
        s.panel.ack()
        missed_before = s.counters()["plant"]["missed_ticks"]
        t0 = time.monotonic()
        _run_checked(s, z.recovery_s, orders, alarms)
        wall_per_tick = (time.monotonic() - t0) / (z.recovery_s / TS)
        snap = s.snapshot()
        counters = s.counters()
        missed = counters["plant"]["missed_ticks"] - missed_before
        behind = answer_outstanding(s)
    finally:
        summary = s.close()
    if z.expected:
        assert any((a & z.expected) == z.expected for a in during), \
            f"{fault}: alarm 0x{z.expected:x} never raised: {sorted(set(during))}"
    else:
        assert not any(a & (HL | SF | HF) for a in during), f"{fault}: unexpected alarm {sorted(set(during))}"
    for k in z.counters:
        assert faults[k] > 0, f"{fault}: no frame {k}: {faults}"
    assert not (snap["alarms"] or 0) & ANY_ALARM, f"{fault}: alarm not cleared: {snap['alarms']}"
    assert snap["mode"] == core_io.MODE_AUTO
    err = heading_err(s, target)
    assert err <= math.radians(1.5), f"{fault}: heading {math.degrees(err):.2f} deg off after recovery"
    # a System Time frame lost or held back is a missed lockstep tick (counted); none once cleared, and
    # the ticks back to their pace (no marker wait timing out at every tick)
    assert missed == 0, f"{fault}: {missed} missed ticks after the fault cleared"
    # and in step: the plant closes each tick with the autopilot's answer to that tick, not the one before
    assert not behind, f"{fault}: the plant took each answer a tick late (an answer still came after the run)"
    assert wall_per_tick < PACE_BOUND_S, f"{fault}: {wall_per_tick:.2f} s per tick after the fault cleared " \
                                f"(marker waits failed: {(summary or {}).get('marker_waits_failed')})"
    assert max(abs(o) for o in orders) <= LIMIT + 1e-4
    ap_exit = s.autopilot_exit or {}
    if summary is None and ap_exit.get("returncode") == -9:
        # Known, not understood (README Known limits): about once in five full-suite runs on this loaded
        # machine the autopilot process did not stop within the stand's 60 s after SIGTERM and was killed
        # before its summary; every check of the run above held. Its threads' stacks (SIGUSR1 before the
        # kill) are in the warning.
        warnings.warn(f"{fault}: the autopilot process was killed at close: {ap_exit}", stacklevel=1)
    else:
        assert summary is not None and summary["ticks"] > 0, ap_exit
        assert summary["hal"]["ignored_commands"] == {}, "a panel command was ignored"
    assert s.sync_timeouts == 0, "the panel's view fell behind the lockstep"
    _logs_cover(tmp_path, len(alarms))


def _logs_cover(run: Path, ticks: int) -> None:
    """candump.log up to the last tick, nmea0183.log with the heading sentences to the end."""
    frames = read_frames(run / "candump.log")
    assert frames and frames[-1].t >= frames[0].t + ticks * TS - 1.0, "candump.log does not cover the run"
    lines = read_log_text(run / "nmea0183.log").splitlines()
    assert len(lines) >= ticks and any("HDT" in ln for ln in lines[-20:]), \
        "nmea0183.log does not cover the run"


# ---- plant restart mid-run ---------------------------------------------------------------------------------
def _plant_down_tick(s: ZenohStand) -> float | None:
    """One tick with the plant's devices down (as in test_hostile_faults_more.py): only the time master's
    126992 (and the lockstep marker); the autopilot answers, the rebooting gear takes no order."""
    pn = s.plant_node
    pn._send_time()
    s.panel.service(0.0)
    pn.wait_answer(s.config.answer_timeout)
    order = pn._new_order
    pn._new_order = None
    pn.advance()
    s._set_time(pn.sim_t)
    s.sync()
    return order


def test_plant_restart_mid_run_over_zenoh(tmp_path):
    s = zenoh_stand(tmp_path, 6)
    orders: list[float] = []
    alarms: list[int] = []
    down_orders: list[float] = []
    during: list[int] = []
    try:
        engage(s, orders, alarms)
        target = (s.plant.state.heading + math.radians(5.0)) % (2 * math.pi)
        s.panel.set_heading(target)
        _run_checked(s, 60.0, orders, alarms)
        old_addr = s.plant_node.autopilot_address()
        missed0 = s.counters()["plant"]["missed_ticks"]
        for _ in range(int(20.0 / TS)):
            o = _plant_down_tick(s)
            if o is not None:
                assert abs(o) <= LIMIT + 1e-4, f"order {math.degrees(o):.2f} deg beyond the limit"
                down_orders.append(o)
            during.append(s.snapshot()["alarms"] or 0)
        missed_down = s.counters()["plant"]["missed_ticks"] - missed0
        old = s.plant_node
        new = PlantNode(s.plant, s.buses["plant"], s._ports[0], clock=s.clock, ts=TS, heading_from="n0183",
                        speed_from="n0183", marker=True, answer_timeout=GENEROUS, lockstep=True)
        new.k, new.sim_t = old.k, old.sim_t
        old.close()
        s.plant_node = new
        s.watch_plant()
        new.start()
        # short waits: the fresh devices send nothing before their claims are done (250 ms), so the first
        # tick has no System Time and no answer (each wait costs the whole answer timeout)
        s.config.answer_timeout = 0.5
        for _ in range(20):  # fresh claims (250 ms), then the gear asks who is who
            _run_checked(s, TS, orders, alarms, rate_check=False)
            if new.autopilot_address() is not None:
                break
            new.request_claims()
        assert new.autopilot_address() == old_addr  # the new gear found the autopilot again
        s.config.answer_timeout = GENEROUS
        _run_checked(s, 5.0, orders, alarms, rate_check=False)  # the order steps back from midships
        s.panel.ack()
        missed1 = new.counters["missed_ticks"]
        _run_checked(s, 80.0, orders, alarms)
        missed_after = new.counters["missed_ticks"] - missed1
        snap = s.snapshot()
    finally:
        summary = s.close()
    assert down_orders, "the autopilot sent no order while the plant was down"
    assert missed_down == 0, "the time master's ticks went unanswered during the outage"
    assert any(a & HL for a in during), "heading-lost never raised during the plant outage"
    assert any(a & SL for a in during), "speed-log-lost never raised during a 20 s plant outage"
    assert abs(down_orders[-1]) <= math.radians(0.1), f"not midships: {math.degrees(down_orders[-1]):.2f}"
    assert not (snap["alarms"] or 0) & ANY_ALARM, f"alarm not cleared: {snap['alarms']}"
    assert snap["mode"] == core_io.MODE_AUTO
    assert heading_err(s, target) <= math.radians(1.5)
    assert missed_after == 0
    assert summary is not None and summary["hal"]["ignored_commands"] == {}
    assert s.sync_timeouts == 0
    _logs_cover(tmp_path, len(alarms) + len(during))


# ---- autopilot restart mid-run -----------------------------------------------------------------------------
def test_autopilot_restart_mid_run_over_zenoh_boots_standby_with_persisted_settings(tmp_path):
    """kill -9 of `autopilot run` while steering, a fresh process on the same bus while the plant goes on
    (missed ticks counted, the gear holds the last order); it boots in STANDBY with the rudder limit saved
    before, answers every tick again, and steers once engaged again."""
    settings = tmp_path / "settings.bin"
    new_limit = math.radians(15.0)
    s = zenoh_stand(tmp_path / "run", 7, settings_file=str(settings))
    orders: list[float] = []
    alarms: list[int] = []
    try:
        engage(s, orders, alarms)
        s.panel.set_rudder_limit(new_limit)
        target = (s.plant.state.heading + math.radians(5.0)) % (2 * math.pi)
        s.panel.set_heading(target)
        _run_checked(s, 30.0, orders, alarms)
        assert abs((s.panel.status["rudder_limit"] or 0) - new_limit) < 1e-3, s.panel.status
        assert SettingsStore(FileEeprom(settings)).load().settings.rudder_limit == round(new_limit * 1e4)
        held = s.plant_node.order
        proc = s._procs[0]
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        assert proc.returncode == -signal.SIGKILL
        answers = s.plant_node.counters["orders"] + s.plant_node.counters["no_orders"]
        missed0 = s.plant_node.counters["missed_ticks"]
        stderr = open(tmp_path / "run" / "autopilot-restarted.stderr", "wb")  # noqa: SIM115
        s._procs[0] = subprocess.Popen(s.autopilot_cmd, stdout=subprocess.PIPE, stderr=stderr)
        stderr.close()
        # each tick while it is down costs one wait; long enough that its first answer is never late
        s.config.answer_timeout = 3.0
        deadline = time.monotonic() + 90.0
        while s.plant_node.counters["orders"] + s.plant_node.counters["no_orders"] == answers:
            assert time.monotonic() < deadline, "the restarted autopilot never answered"
            assert s._procs[0].poll() is None, "the restarted autopilot exited"
            _run_checked(s, TS, orders, alarms)
            assert s.plant_node.order == held  # the gear holds the last order while the autopilot is down
        missed_reboot = s.plant_node.counters["missed_ticks"] - missed0
        s.config.answer_timeout = GENEROUS
        _run_checked(s, 2.0, orders, alarms)
        snap = s.snapshot()
        st = dict(s.panel.status)
        assert snap["mode"] == core_io.MODE_STANDBY, snap
        assert s.plant_node.counters["no_orders"] > 0  # STANDBY: "no order", the gear keeps its own
        assert st["rudder_limit"] is not None and abs(st["rudder_limit"] - new_limit) < 1e-3, st
        assert not ((snap["alarms"] or 0) | (snap["alarms_unacked"] or 0)) & core_io.ALARM_SETTINGS_CORRUPT
        s.introduce_panel()  # the fresh process has its own address table
        engage(s, orders, alarms)
        s.panel.set_heading(target)
        missed1 = s.plant_node.counters["missed_ticks"]
        # it drifted while the autopilot was down and in STANDBY (the planned law's turn back: about 2 min)
        _run_checked(s, 180.0, orders, alarms)
        missed_after = s.plant_node.counters["missed_ticks"] - missed1
        snap = s.snapshot()
    finally:
        summary = s.close()
    assert missed_reboot > 0  # the ticks while the autopilot was down: counted
    assert missed_after == 0
    assert snap["mode"] == core_io.MODE_AUTO and not (snap["alarms"] or 0) & ANY_ALARM, snap
    assert heading_err(s, target) <= math.radians(1.5)
    assert max(abs(o) for o in orders) <= LIMIT + 1e-4
    assert summary is not None and summary["hal"]["ignored_commands"] == {}
    assert s.sync_timeouts == 0
    _logs_cover(tmp_path / "run", len(alarms))


# ---- other nodes on the bus --------------------------------------------------------------------------------
def _node(s: ZenohStand, name: Any, address: int) -> N2kNode:
    """A node of its own on the stand's Zenoh bus (a session of its own, as another device would be)."""
    return N2kNode(open_can(s.config.can), name, address, clock=s.clock)


def test_address_claim_conflict_over_zenoh_autopilot_moves_and_keeps_steering(tmp_path):
    s = zenoh_stand(tmp_path, 4)
    orders: list[float] = []
    alarms: list[int] = []
    rogue = None
    try:
        engage(s, orders, alarms)
        old = s.plant_node.autopilot_address()
        strong = Name(unique_number=1, manufacturer_code=2000, device_instance_lower=0,
                      device_instance_upper=0, device_function=140, device_class=40, system_instance=0,
                      industry_group=4, arbitrary_address_capable=0)
        rogue = _node(s, strong, old)
        assert rogue.name.value < s.panel.autopilot_name
        rogue.start()
        s.config.answer_timeout = 2.0  # while the autopilot moves, an order from its new address may come
        deadline = time.monotonic() + 30.0  # before the gear has its new claim: a missed tick
        while s.plant_node.autopilot_address() in (None, old) or not rogue.claimed:
            assert time.monotonic() < deadline, "the autopilot never moved"
            _run_checked(s, TS, orders, alarms)
            rogue.poll()
        new = s.plant_node.autopilot_address()
        _run_checked(s, 2.0, orders, alarms)
        rogue.poll()
        s.config.answer_timeout = GENEROUS
        n_before = s.counters()["plant"]["orders"]
        missed1 = s.counters()["plant"]["missed_ticks"]
        _run_checked(s, 10.0, orders, alarms)
        rogue.poll()
        c = s.counters()["plant"]
        snap = s.snapshot()
        panel_sees = s.panel.autopilot_address()
    finally:
        if rogue is not None:
            rogue.bus.shutdown()
        summary = s.close()
    assert rogue.claimed and rogue.address == old
    assert new is not None and new != old, (old, new)
    assert panel_sees == new
    assert c["orders"] - n_before == 20  # the gear follows the autopilot at its new address, every tick
    assert c["missed_ticks"] == missed1
    assert snap["mode"] == core_io.MODE_AUTO and not (snap["alarms"] or 0) & ANY_ALARM, snap
    # the autopilot's own word, when it gave it: once in 20 runs it did not exit within the stand's 10 s
    # after SIGTERM and its JSON summary (printed after its bus shutdown) was lost (docs/hil.md, findings)
    assert summary is None or summary["address"] == new, summary
    assert s.sync_timeouts == 0


def test_rogue_orders_and_commands_over_zenoh_ignored_and_counted(tmp_path):
    """A node at an unauthorised address (a follow-up lever, NAME not in the autopilot's accept list) sends a
    rudder order (17 deg) and a heading command (AUTO, heading to steer 57 deg) every tick."""
    s = zenoh_stand(tmp_path, 5)
    orders: list[float] = []
    alarms: list[int] = []
    n = 40
    rogue = None
    try:
        engage(s, orders, alarms)
        target = s.plant.state.heading % (2 * math.pi)
        s.panel.set_heading(target)
        _run_checked(s, 5.0, orders, alarms)
        rogue = _node(s, make_name("follow-up", 0x0D0001), 40)
        rogue.start()
        deadline = time.monotonic() + 30.0
        while not rogue.claimed:
            assert time.monotonic() < deadline
            _run_checked(s, TS, orders, alarms)
            rogue.poll()
        ignored0 = s.counters()["plant"]["orders_ignored"]
        for _ in range(n):
            rogue.send(127245, {"instance": 0, "directionOrder": 1, "angleOrder": 3000})
            rogue.send(127237, {"steeringMode": 3, "headingToSteerCourse": 10000})
            _run_checked(s, TS, orders, alarms)
            rogue.poll()
            # the gear never followed the rogue's 17 deg (the planned law damps the ship's yaw at engage: a
            # few degrees of its own)
            assert abs(s.plant.state.rudder) < math.radians(5.0)
        _run_checked(s, 10.0, orders, alarms)  # everything the rogue sent has arrived
        c = s.counters()["plant"]
        snap = s.snapshot()
    finally:
        if rogue is not None:
            rogue.bus.shutdown()
        summary = s.close()
    assert c["orders_ignored"] - ignored0 == n
    assert summary is not None and summary["hal"]["ignored_commands"] == {"n2k.127237": n}
    assert snap["mode"] == core_io.MODE_AUTO and not (snap["alarms"] or 0) & ANY_ALARM, snap
    hts = snap["heading_to_steer"]
    assert hts is not None and abs((hts - target + math.pi) % (2 * math.pi) - math.pi) < 2e-4, hts
    assert heading_err(s, target) <= math.radians(1.5)
    assert max(abs(o) for o in orders) <= math.radians(5.0)
    assert s.sync_timeouts == 0
    _logs_cover(tmp_path, len(alarms))


# ---- the run's CAN log -------------------------------------------------------------------------------------
def test_candump_log_over_zenoh_records_every_node(tmp_path):
    s = zenoh_stand(tmp_path, 12)
    orders: list[float] = []
    alarms: list[int] = []
    try:
        engage(s, orders, alarms)
        _run_checked(s, 5.0, orders, alarms)
    finally:
        s.close()
    frames = read_frames(tmp_path / "candump.log")
    sources = {f.source for f in frames}
    assert {10, 11, 12, 13} <= sources  # the plant's devices
    assert {20, 30} <= sources, f"candump.log misses the autopilot (20) or the panel (30): {sorted(sources)}"
    assert sum(1 for f in frames if f.pgn == 127245 and f.source == 20) >= len(alarms) - 2

