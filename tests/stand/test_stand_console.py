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
            assert v["alarms_unacked"] == 1  # the 65300's alarmsUnacked, under the snapshot's key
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


# --- issue 14 item 7: unacknowledged alarms, the [ and ] keys, a hosted scenario's events, sim time as
# HH:MM:SS, no rudder order in STANDBY


class RuntimeLikeStand(FakeStand):
    """The runtime's snapshot: the unacknowledged alarms under `alarms_unacked`, and the rudder order the
    plant holds even in STANDBY (the last one it got)."""

    def snapshot(self):
        snap = super().snapshot()
        snap["rudder_order"] = self.order
        snap["alarms_unacked"] = self.unacked
        return snap


async def _until(pilot, cond, deadline_s=10.0):
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < deadline_s, "condition not met before the deadline"
        await pilot.pause(0.05)


def _text(app, wid):
    return str(app.query_one(wid).render())


def test_console_shows_unacked_alarms_from_the_bus():
    channel = f"console-unacked-{time.monotonic_ns()}"
    panel = BridgePanel(can.Bus(interface="virtual", channel=channel), time.monotonic, DEFAULT_NAME)
    panel.start()
    ap = FakeAutopilot(channel)  # 65300 with alarms 1 and alarmsUnacked 1 (off_heading)
    app = ConsoleApp(BusSource(panel), refresh_s=0.05)

    async def scenario():
        async with app.run_test() as pilot:

            t0 = time.monotonic()
            while app.last_view.get("alarms_unacked") != 1:
                assert time.monotonic() - t0 < 10.0
                ap.service()
                await pilot.pause(0.05)
            await pilot.pause(0.1)
            assert "unacknowledged: off_heading" in _text(app, "#alarms")  # today: never shown

    try:
        asyncio.run(scenario())
    finally:
        panel.node.bus.shutdown()
        ap.node.bus.shutdown()


def test_console_hosted_view_unacked_keys_sim_time_and_standby():
    stand = RuntimeLikeStand(heading=1.0)
    stand.unacked = 1
    stand.alarms = 1
    stand.order = math.radians(7.0)  # the last order the gear got; the autopilot is in STANDBY (mode 0)
    stand.sim_time = 3723.0
    app = ConsoleApp(StandSource(stand, speedup=1.0), refresh_s=0.05)

    async def scenario():
        async with app.run_test() as pilot:
            await _until(pilot, lambda: app.last_view.get("mode") == 0)
            await pilot.pause(0.1)
            assert "unacknowledged: off_heading" in _text(app, "#alarms")
            assert "[ and ] ±10°" in _text(app, "#message")  # today: "←/→ ±1°,  ±10°"
            assert "sim time 01:02:03" in _text(app, "#bus")  # today: "sim time  1.034 h"
            rudder = _text(app, "#rudder")
            assert "+7.0°" not in rudder.split("rudder angle")[0]  # STANDBY: no rudder order shown
            assert "rudder order   --" in rudder
            stand.mode = 1  # engaged: the order is shown again
            await _until(pilot, lambda: app.last_view.get("mode") == 1)
            await pilot.pause(0.1)
            assert "rudder order   --" not in _text(app, "#rudder")

    asyncio.run(scenario())


def test_plain_and_hms():
    from textual.content import Content

    from stand.console import hms, plain

    for text in ("[ and ] ±10°", "[b]not bold[/b]", "a [red] b"):
        assert Content.from_markup(plain(text)).plain == text
    assert hms(0) == "00:00:00" and hms(3723.9) == "01:02:03" and hms(102 * 3600 + 5) == "102:00:05"


def test_a_hosted_scenarios_events_play():
    from stand.console import ScenarioPlayer
    from stand.scenario import loads

    sc = loads(
        """
name = "played"
duration = "00:10:00"
[initial]
heading_deg = 60
speed_m_s = 7
[[event]]
t = 0
action = "engage"
heading_deg = 90
[[event]]
t = 10
action = "speed"
speed_m_s = 5
[[event]]
t = 30
action = "heading"
heading_deg = 120
[[event]]
t = 40
action = "fault"
fault = "dropout"
sensor = "gyro"
duration_s = 20
[[event]]
t = 90
action = "ack"
""",
        "played.toml",
    )
    stand = FakeStand(heading=math.radians(60.0))
    clock = [0.0]
    player = ScenarioPlayer(sc, stand, sc.initial)
    src = StandSource(stand, speedup=1.0, clock=lambda: clock[0], player=player)
    src.step()
    for _ in range(12):  # 120 s of sim time, 10 s a step
        clock[0] += 10.0
        src.step()
    sent = stand.panel.sent
    assert [n for n, _ in sent] == ["engage", "set_heading", "set_heading", "ack"]  # today: nothing played
    assert sent[1][1] == pytest.approx(math.radians(90)) and sent[2][1] == pytest.approx(math.radians(120))
    assert stand.speed_order == pytest.approx(5.0)
    assert stand.injected == [("gyro", {"mode": "dropout"})] and stand.cleared == ["gyro"]
    v = src.view()
    assert v["speed_order"] == pytest.approx(5.0) and "acknowledge" in v["played"]


def test_console_marks_a_rectified_unacknowledged_alarm():
    # issue 14 item 6: 65300 `alarms` is the active condition alone; a heading lost whose gyro came back
    # while nobody acknowledged it is unacknowledged and rectified
    stand = RuntimeLikeStand(heading=1.0)
    stand.alarms = 1  # off heading: still active
    stand.unacked = 1 | 2  # and heading lost: gone, not yet acknowledged
    app = ConsoleApp(StandSource(stand, speedup=1.0), refresh_s=0.05)

    async def scenario():
        async with app.run_test() as pilot:
            await _until(pilot, lambda: app.last_view.get("alarms_unacked") == 3)
            await pilot.pause(0.1)
            text = _text(app, "#alarms")
            assert "alarms  off_heading\n" in text, text
            assert "unacknowledged: off_heading, heading_lost (rectified)" in text, text

    asyncio.run(scenario())
