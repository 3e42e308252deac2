"""`stand console` through textual's test pilot: the keys send the bridge panel's bus messages to an
autopilot node on a python-can virtual bus, and the view shows what the autopilot reports."""

from __future__ import annotations

import asyncio
import math
import time

import can
import pytest
from stand_fakes import FakeStand

from bus.devices.panel import BridgePanel
from bus.n2k import proprietary as status_pgn
from bus.n2k.node import N2kNode
from bus.n2k.pgns import PGNS
from firmware.node import DEFAULT_NAME
from stand.console import BusSource, ConsoleApp, StandSource


class FakeAutopilot:
    """Answers with status frames and records the commands it receives."""

    def __init__(self, channel: str) -> None:
        self.node = N2kNode(can.Bus(interface="virtual", channel=channel), DEFAULT_NAME, 20)
        self.node.start()
        self.got: list[tuple[int, dict | None, bytes]] = []

    def service(self) -> None:
        for m in self.node.poll(0.0):
            self.got.append((m.pgn, m.raw, m.payload))
        htc = PGNS[127237].encode(
            {
                "steeringMode": 3,
                "headingToSteerCourse": 15708,
                "vesselHeading": 15000,
                "rudderLimit": 1745,
                "commandedRudderAngle": 300,
            }
        )
        self.node.send_payload(127237, htc)
        self.node.send_payload(
            status_pgn.STATUS_PGN, status_pgn.encode_status(1, 2, 1, 1, 15708, 4), prio=status_pgn.PRIORITY
        )


async def _settle(pilot, ap, seconds=0.6):
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        ap.service()
        await pilot.pause(0.05)


def test_console_keys_send_panel_commands():
    channel = f"console-test-{time.monotonic_ns()}"
    panel = BridgePanel(can.Bus(interface="virtual", channel=channel), time.monotonic, DEFAULT_NAME)
    panel.start()
    ap = FakeAutopilot(channel)  # its address claim reaches the panel
    app = ConsoleApp(BusSource(panel), refresh_s=0.05)

    async def scenario():
        async with app.run_test() as pilot:
            await _settle(pilot, ap, 1.0)
            v = app.last_view
            assert v["mode"] == 1 and v["controller"] == 2
            assert v["heading_to_steer"] == pytest.approx(1.5708)
            assert v["heading"] == pytest.approx(1.5)
            assert v["alarms"] == 1
            assert v["unacked"] == 1  # the 65300's alarmsUnacked (the view once read a key that is not there)
            ap.got.clear()
            await pilot.press("e")
            await pilot.press("right")
            await pilot.press("a")
            await pilot.press("s")
            await pilot.press("up")
            await _settle(pilot, ap, 0.6)
            assert "need a hosted stand" in app.message
            text = str(app.query_one("#alarms").render())
            assert "off_heading" in text
            assert "unacknowledged: off_heading" in text

    asyncio.run(scenario())
    panel.node.bus.shutdown()
    ap.node.bus.shutdown()
    src = panel.node.address
    htc = [raw for pgn, raw, _ in ap.got if pgn == 127237 and raw is not None]
    modes = [r["steeringMode"] for r in htc if r["steeringMode"] != 0x7 and r["steeringMode"] < 7]
    assert 3 in modes and 0 in modes  # engage (heading control) and standby
    hts = [r["headingToSteerCourse"] for r in htc if r["headingToSteerCourse"] != 0xFFFF]
    assert any(abs(h - (15708 + round(math.radians(1) * 1e4))) <= 1 for h in hts)
    cmds = [status_pgn.decode_command(p) for pgn, _, p in ap.got if pgn == status_pgn.COMMAND_PGN]
    assert any(c is not None and c[0] == status_pgn.CMD_ACK for c in cmds)
    assert src is not None


def test_console_hosted_stand_speed_and_heading():
    stand = FakeStand(heading=1.0)
    src = StandSource(stand, speedup=200.0)
    app = ConsoleApp(src, refresh_s=0.05)

    async def scenario():
        async with app.run_test() as pilot:
            await pilot.press("e")
            await pilot.pause(0.2)
            await pilot.press("]")
            await pilot.press("up")
            await pilot.pause(0.3)
            assert "speed order" in app.message

    asyncio.run(scenario())
    names = [n for n, _ in stand.panel.sent]
    assert names[:2] == ["engage", "set_heading"]
    assert stand.panel.sent[1][1] == pytest.approx(1.0 + math.radians(10), abs=0.02)
    assert stand.speed_order == pytest.approx(7.5, abs=0.05)
    assert stand.sim_time > 0
