"""`plant_emulator.session.PlantSession`: the one plant-side session (boot, address claims, the panel's
settle, the panel's view) that `ship-plant run` and the stand both use (issue 13 item 4)."""

from __future__ import annotations

import itertools

import can
import pytest

from bus.devices.panel import BridgePanel
from bus.echo import EchoWatch
from bus.n2k.claim import Name
from bus.n2k.node import N2kNode
from bus.observed import ObservedBus
from plant_emulator.node import AUTOPILOT_ADDRESS, AUTOPILOT_NAME, PlantNode
from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.session import PlantSession, SessionError

_channels = itertools.count()


def _rig(with_autopilot: bool = True):  # type: ignore[no-untyped-def]
    ch = f"session-{next(_channels)}"
    pending = EchoWatch()
    plant_bus = ObservedBus(can.Bus(interface="virtual", channel=ch), on_recv=[pending.seen], owns_inner=True)
    node = PlantNode(Plant(PlantConfig(model="paper")), plant_bus, None, ts=0.1)
    panel_bus = ObservedBus(can.Bus(interface="virtual", channel=ch), on_send=[pending.sent], owns_inner=True)
    panel = BridgePanel(panel_bus, node.clock, AUTOPILOT_NAME)
    ap = None
    if with_autopilot:  # a stand-in with the autopilot's NAME: all the boot needs is its claim
        ap = N2kNode(can.Bus(interface="virtual", channel=ch), Name.from_int(AUTOPILOT_NAME),
                     AUTOPILOT_ADDRESS, clock=node.clock)
    times: list[float] = []
    session = PlantSession(node, panel, pending=pending, wall=0.5, on_time=times.append,
                           services=[ap.poll] if ap else [], starts=[ap.start] if ap else [])
    return session, node, panel, ap, times


def _close(*buses: can.BusABC) -> None:
    for b in buses:
        b.shutdown()


def test_boot_claims_at_minus_half_a_second_and_finds_the_autopilot() -> None:
    session, node, panel, ap, times = _rig()
    try:
        assert session.boot() is True
        assert times == [-0.5, -0.4, -0.3, -0.2, -0.1, 0.0, 0.0]  # five 0.1 s steps, then System Time 0
        assert node.sim_t == 0.0
        assert node.autopilot_address() == AUTOPILOT_ADDRESS
        assert panel.autopilot_address() == AUTOPILOT_ADDRESS and session.found()
    finally:
        node.close()
        _close(node.bus, panel.node.bus, ap.bus)


def test_an_external_boot_without_an_autopilot_says_so() -> None:
    session, node, panel, _, _ = _rig(with_autopilot=False)
    try:
        with pytest.raises(SessionError) as err:
            session.boot(external=True, deadline=0.3)
        assert err.value.reason == "no_autopilot"
        with pytest.raises(SessionError) as err:
            session.boot(external=True, deadline=5.0, exited=lambda: 3)
        assert err.value.reason == "process_exited" and "exited with 3" in str(err.value)
        assert session.boot(external=True, deadline=5.0, stop=lambda: True) is False
    finally:
        node.close()
        _close(node.bus, panel.node.bus)


def test_settle_waits_until_the_panels_frames_are_back_on_the_plants_handle() -> None:
    session, node, panel, ap, _ = _rig()
    try:
        session.boot()
        session.settle()  # nothing pending: no wait
        assert session.command_waits == 0
        panel.engage()
        assert session.pending  # sent, not yet seen by the plant's handle
        session.settle()
        assert not session.pending and session.command_waits == 1 and session.timeouts == 0
        session.pending.sent(can.Message(arbitration_id=0x1, data=b"never"))  # a frame that never comes
        session.settle()
        assert not session.pending and session.timeouts == 1 and session.settle_timeouts == 1
        session.faulty = lambda: True  # a bus fault on: no wait, the count re-based
        session.pending.sent(can.Message(arbitration_id=0x2, data=b"lost"))
        session.settle()
        assert not session.pending and session.command_waits == 2 and session.timeouts == 1
    finally:
        node.close()
        _close(node.bus, panel.node.bus, ap.bus)
