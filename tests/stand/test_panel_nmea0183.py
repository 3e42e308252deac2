"""The bridge panel over NMEA 0183 (`via="n0183"`): its HTC and ACN sentences come from the bus builders,
parse with the bus's strict parser and give the autopilot's HAL the commands the panel meant."""

from __future__ import annotations

import math

import can

from bus.devices.panel import BridgePanel
from bus.nmea0183 import parse_line
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.n0183_in import N0183Input
from firmware.node import Codes


class _Port:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def write_line(self, line: str) -> None:
        self.lines.append(line)

    def read_lines(self) -> list[str]:
        return []


def test_panel_sentences_reach_the_hal_as_commands():
    bus = can.Bus(interface="virtual", channel="panel-n0183", ignore_config=True)
    port = _Port()
    try:
        panel = BridgePanel(bus, lambda: 1_780_272_000.0 + 3723.25, 0, port=port, via="n0183")
        panel.engage()
        panel.set_heading(math.radians(123.4))
        panel.set_rudder_limit(math.radians(20))
        panel.set_off_heading_limit(math.radians(15))
        panel.set_heading(math.radians(359.97))  # rounds to 360.0: sent as 0.0, the same heading
        panel.standby()
        panel.ack()
    finally:
        bus.shutdown()
    assert [parse_line(line).sentence_type for line in port.lines] == ["HTC"] * 6 + ["ACN"]
    assert port.lines[0].startswith("$IIHTC,V,,,S,,,,,,,,,T*")
    assert port.lines[1].startswith("$IIHTC,V,,,,,,,,,123.4,,,T*")
    assert port.lines[4].startswith("$IIHTC,V,,,,,,,,,0.0,,,T*")
    assert port.lines[6].startswith("$IIACN,010203.25,,,,A,C*")
    latch = InputLatch()
    hal = N0183Input(latch, Codes, AcceptPolicy.parse(["port:local:panel"]), heading=True, speed=True)
    for line in port.lines:
        hal.feed(line, "local:panel")
    assert not latch.drops
    assert list(latch.commands) == [
        (Codes.ENGAGE, 0),
        (Codes.SET_HEADING, round(math.radians(123.4) * 1e4)),
        (Codes.SET_RUDDER_LIMIT, round(math.radians(20) * 1e4)),
        (Codes.SET_OFF_HEADING_LIMIT, round(math.radians(15) * 1e4)),
        (Codes.SET_HEADING, 0),
        (Codes.STANDBY, 0),
        (Codes.ACK, 0),
    ]
