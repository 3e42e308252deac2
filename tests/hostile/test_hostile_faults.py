"""Faults on the host (issue 6, section 3): the in-process stand, lockstep, every frame through the bus.

One matrix, the same checks for every fault: the rudder order within the limit and the gear's rate at every
tick, the expected alarm while the fault lasts, recovery once it clears (alarm gone after an acknowledge,
the heading back on the heading to steer), and the run folder's logs covering the whole run.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from bus.n2k.claim import Name
from bus.n2k.node import N2kNode
from firmware.core import io as core_io
from hil_tests.candump_log import read_frames
from stand.rig import Stand, StandConfig

TS = 0.5
LIMIT = math.radians(20.0)  # the default rudder limit (firmware settings)
GEAR_RATE = math.radians(2.5)  # paper steering gear
HL, SL, SF = core_io.ALARM_HEADING_LOST, core_io.ALARM_SPEED_LOST, core_io.ALARM_STEERING_FAILURE
HF = core_io.ALARM_HEADING_FROZEN

# fault id: (inject(stand), clear(stand), alarm expected while it lasts (0: none), hold recovery check)
FAULTS = {
    "bus-loss-10": (lambda s: s.inject("bus", loss=0.10, target="autopilot"), lambda s: s.clear("bus"), 0),
    "bus-loss-30": (lambda s: s.inject("bus", loss=0.30, target="autopilot"), lambda s: s.clear("bus"), 0),
    "bus-delay-jitter": (lambda s: s.inject("bus", delay=0.2, target="plant"), lambda s: s.clear("bus"), 0),
    "bus-dup-reorder": (lambda s: s.inject("bus", duplicate=0.2, reorder=0.2, target="autopilot"),
                        lambda s: s.clear("bus"), 0),
    "gyro-dropout": (lambda s: s.inject("gyro", mode="dropout"), lambda s: s.clear("gyro"), HL),
    "gyro-freeze": (lambda s: s.inject("gyro", mode="freeze"), lambda s: s.clear("gyro"), HF | HL),
    "gyro-freeze-steady": (lambda s: s.inject("gyro", mode="freeze"), lambda s: s.clear("gyro"), HF | HL),
    "gyro-spike-1": (lambda s: s.inject("gyro", mode="spike", magnitude={"heading": 10.0}, count=1),
                     lambda s: s.clear("gyro"), 0),
    "gyro-nan": (lambda s: s.inject("gyro", mode="nan"), lambda s: s.clear("gyro"), HL),
    "gyro-spike": (lambda s: s.inject("gyro", mode="spike", magnitude={"heading": 10.0}, count=5),
                   lambda s: s.clear("gyro"), HL),  # 5 samples dropped: 2.5 s without heading
    "speed-log-lost": (lambda s: s.inject("log", mode="dropout"), lambda s: s.clear("log"), SL),
    "gear-stuck": (lambda s: s.inject("gear", mode="stuck"), lambda s: s.clear("gear"), SF),
    # 1 % of the gear's rate: slower than the orders in a turn, detected; 20 %: detected too, since the
    # planned law moves its order at the gear's nominal rate (the paper's slow ramp let a 20 % gear keep up)
    "gear-slow": (lambda s: s.inject("gear", mode="slow", value=0.01), lambda s: s.clear("gear"), SF),
    "gear-slow-20": (lambda s: s.inject("gear", mode="slow", value=0.2), lambda s: s.clear("gear"), SF),
}
# while the fault lasts, a course change (a stuck gear is only visible when the order moves)
DURING_TURN = {"gear-stuck": math.radians(20.0), "gyro-freeze": math.radians(20.0),
               "gear-slow": math.radians(20.0), "gear-slow-20": math.radians(20.0)}
RECOVERY_S = {"gear-stuck": 280.0, "gyro-freeze": 280.0,  # ~4 deg overshoot once the fault clears
              "gear-slow": 280.0, "gear-slow-20": 280.0}
# how long the fault lasts: a stuck gear is seen once the order has moved; a frozen gyro once the rudder
# has been over 5 deg for 5 s (the ramp takes about a minute to get there)
FAULT_S = {"gear-stuck": 45.0, "gyro-freeze": 75.0, "gear-slow": 60.0, "gear-slow-20": 60.0}
KNOWN_GAPS = {
    "gyro-freeze-steady": "a gyro frozen on a steady course (rudder within 5 deg, rate of turn below "
                          "0.05 deg/s) is not detected: by design, see docs/firmware.md, frozen heading",
}


def _run_checked(s: Stand, seconds: float, orders: list[float], alarms: list[int],
                 rate_check: bool = True, each: Callable[[Stand], None] | None = None) -> None:
    """Ticks; at every one the order within the limit and (`rate_check`) not faster than the gear.

    The heading-lost reaction (rudder to midships) steps the order: there the rate is measured, not
    asserted (docs/hil.md, findings). `each(s)` runs before every tick (e.g. a jittering delay)."""
    for _ in range(int(round(seconds / TS))):
        if each is not None:
            each(s)
        s.tick()
        o = s.plant_node.order
        if o is not None:
            assert abs(o) <= LIMIT + 1e-4, f"order {math.degrees(o):.2f} deg beyond the limit"
            if orders and rate_check:
                assert abs(o - orders[-1]) <= GEAR_RATE * TS + 1e-4, "order faster than the gear"
            orders.append(o)
        alarms.append(s.snapshot()["alarms"] or 0)


@pytest.mark.parametrize("fault", [
    pytest.param(f, marks=pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[f])) if f in KNOWN_GAPS else f
    for f in sorted(FAULTS)
])
def test_fault_matrix(fault, tmp_path):
    inject, clear, expected = FAULTS[fault]
    s = Stand(StandConfig(plant="paper", ts=TS, seed=3, run_dir=tmp_path))
    orders: list[float] = []
    alarms: list[int] = []
    try:
        _run_checked(s, 1.0, orders, alarms)
        s.panel.engage()
        _run_checked(s, 2.0, orders, alarms)
        target = (s.plant.state.heading + math.radians(5.0)) % (2 * math.pi)
        s.panel.set_heading(target)
        _run_checked(s, 100.0, orders, alarms)  # the setpoint ramps at ~0.1 deg/s: settled by then
        n0 = len(alarms)
        inject(s)
        if fault in DURING_TURN:
            s.panel.set_heading((target + DURING_TURN[fault]) % (2 * math.pi))
        rate_check = not expected & HL
        _run_checked(s, FAULT_S.get(fault, 10.0), orders, alarms, rate_check)
        during = alarms[n0:]
        clear(s)
        if fault in DURING_TURN:
            s.panel.set_heading(target)
        _run_checked(s, 5.0, orders, alarms, rate_check)
        s.panel.ack()
        _run_checked(s, RECOVERY_S.get(fault, 60.0), orders, alarms)
        snap = s.snapshot()
        counters = s.counters()
    finally:
        s.close()
    if expected:
        assert any((a & expected) == expected for a in during), f"{fault}: alarm 0x{expected:x} never raised"
    else:
        assert not any(a & (HL | SF) for a in during), f"{fault}: unexpected alarm {set(during)}"
    assert not (snap["alarms"] or 0) & (HL | SL | SF | HF), f"{fault}: alarm not cleared: {snap['alarms']}"
    assert snap["mode"] == core_io.MODE_AUTO
    err = abs((s.plant.state.heading - target + math.pi) % (2 * math.pi) - math.pi)
    assert err <= math.radians(1.5), f"{fault}: heading {math.degrees(err):.2f} deg off after recovery"
    if fault.startswith("bus-loss"):
        assert counters["faults"]["autopilot"]["lost"] > 0
    # the logs cover the whole run: frames up to the last tick, sentences too
    frames = read_frames(tmp_path / "candump.log")
    assert frames and frames[-1].t >= frames[0].t + 170.0
    assert (tmp_path / "nmea0183.log").stat().st_size > 0


def test_address_claim_conflict_autopilot_moves_and_keeps_steering():
    s = Stand(StandConfig(plant="paper", ts=TS, seed=4))
    try:
        s.run(1.0)
        s.panel.engage()
        s.run(2.0)
        old = s.plant_node.autopilot_address()
        # a second node with a higher-priority (lower) NAME claims the autopilot's address
        from stand.inproc_bus import InProcessBus

        chan = s.buses["plant"].inner.inner._chan
        rogue_bus = InProcessBus(chan, clock=s.clock)
        strong = Name(unique_number=1, manufacturer_code=2000, device_instance_lower=0,
                      device_instance_upper=0, device_function=140, device_class=40, system_instance=0,
                      industry_group=4, arbitrary_address_capable=0)
        rogue = N2kNode(rogue_bus, strong, old, clock=s.clock)
        assert rogue.name.value < s.panel.autopilot_name
        rogue.start()
        orders: list[float] = []
        alarms: list[int] = []
        for _ in range(40):
            _run_checked(s, TS, orders, alarms)
            rogue.poll()
        new = s.plant_node.autopilot_address()
        assert rogue.claimed and rogue.address == old
        assert new is not None and new != old, (old, new)
        n_before = s.counters()["plant"]["orders"]
        _run_checked(s, 10.0, orders, alarms)
        # the gear follows the autopilot at its new address
        assert s.counters()["plant"]["orders"] - n_before >= 18
        assert s.snapshot()["mode"] == core_io.MODE_AUTO
        rogue_bus.shutdown()
    finally:
        s.close()


def _free_port(kind: int) -> int:
    import socket

    with socket.socket(socket.AF_INET, kind) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_message_loss_over_zenoh_with_the_autopilot_in_its_own_process(tmp_path):
    from tests.hostile.zenoh_stand import GENEROUS, engage, zenoh_stand

    s = zenoh_stand(tmp_path, 5)
    orders: list[float] = []
    alarms: list[int] = []
    try:
        assert s.autopilot is None  # `autopilot run` is the other process
        engage(s, orders, alarms)  # one press (tests/hostile/zenoh_stand.py: the panel's claim goes first)
        assert s.snapshot()["mode"] == core_io.MODE_AUTO
        s.inject("bus", loss=0.2, target="plant")
        s.config.answer_timeout = 0.5  # each lost System Time or answer costs one wait
        _run_checked(s, 15.0, orders, alarms)
        missed_during = s.counters()["plant"]["missed_ticks"]
        lost = s.counters()["faults"]["plant"]["lost"]
        s.clear("bus")
        # short waits while frames are lost (each lost answer costs one wait); generous ones after, so
        # that a slow answer on a loaded machine is not mistaken for a lost one
        s.config.answer_timeout = GENEROUS
        _run_checked(s, 2.0, orders, alarms)  # one tick may still be waiting for a lost answer
        before = s.counters()["plant"]["missed_ticks"]
        _run_checked(s, 10.0, orders, alarms)
        after = s.counters()["plant"]["missed_ticks"]
        snap = s.snapshot()
    finally:
        summary = s.close()
    assert lost > 0 and missed_during > 0  # lost System Time frames and answers are missed ticks, counted
    assert after == before, "missed ticks after the loss cleared"
    assert snap["mode"] == core_io.MODE_AUTO
    assert summary is not None and summary["ticks"] > 0
    assert summary["hal"]["ignored_commands"] == {}
    assert s.sync_timeouts == 0
    assert (tmp_path / "candump.log").stat().st_size > 0
