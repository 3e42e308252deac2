"""NAV's settings on the wire (issue 19): the cross-track error limit and the lookahead (core commands
CMD_SET_XTE_LIMIT / CMD_SET_LOOKAHEAD) from 65301 commands 4 / 5 (NMEA 2000) and the proprietary $PSSTN
(NMEA 0183), through the HAL into the core; the bridge panel sends them; out-of-range values are dropped and
counted, never reach the core."""

from __future__ import annotations

import pytest

from bus import nmea0183
from bus.n2k import pgns, proprietary
from firmware.core import Inputs, Outputs, State, io, reset, step
from firmware.design.config import design_for
from firmware.hal import wire
from firmware.hal.accept import AcceptPolicy
from firmware.hal.inputs import InputLatch
from firmware.hal.n0183_in import N0183Input
from firmware.hal.n2k_in import N2kInput
from firmware.node import Codes


def _n2k() -> tuple[InputLatch, N2kInput]:
    latch = InputLatch()
    return latch, N2kInput(latch, Codes, AcceptPolicy.parse(["name:0x1234"]), heading=True, speed=True,
                           name_table={30: 0x1234, 40: 0x9999})


def _n0183() -> tuple[InputLatch, N0183Input]:
    latch = InputLatch()
    pol = AcceptPolicy.parse(["port:local:panel"])
    return latch, N0183Input(latch, Codes, pol, heading=True, speed=True)


def test_the_hal_bounds_are_the_cores() -> None:
    assert (wire.XTE_LIMIT_MIN, wire.XTE_LIMIT_MAX) == (io.XTE_LIMIT_MIN, io.XTE_LIMIT_MAX)
    assert wire.LOOKAHEAD_MAX == io.LOOKAHEAD_MAX
    from bus.devices import panel
    from firmware.core import track

    assert wire.LOOKAHEAD_MIN == track.NAV_LA_MIN == panel.LOOKAHEAD_MIN_M
    assert (panel.XTE_LIMIT_MIN_M, panel.XTE_LIMIT_MAX_M) == (io.XTE_LIMIT_MIN, io.XTE_LIMIT_MAX)
    assert panel.LOOKAHEAD_MAX_M == io.LOOKAHEAD_MAX
    assert pgns.LOOKUPS["STEERING_STAND_COMMAND"][4] == "SetXteLimit"
    assert pgns.LOOKUPS["STEERING_STAND_COMMAND"][5] == "SetLookahead"


def test_65301_commands_4_and_5_reach_the_core_commands() -> None:
    latch, d = _n2k()
    for code, arg in ((4, 250), (5, 800), (5, 0), (4, 9), (4, 10001), (5, 5), (5, -20)):
        d.feed(proprietary.COMMAND_PGN, 30, proprietary.encode_command(code, arg))
    d.feed(proprietary.COMMAND_PGN, 40, proprietary.encode_command(4, 300))  # a NAME not accepted
    assert list(latch.commands) == [(Codes.SET_XTE_LIMIT, 250), (Codes.SET_LOOKAHEAD, 800),
                                    (Codes.SET_LOOKAHEAD, 0)]
    assert latch.drops["command.range"] == 4 and sum(latch.ignored.values()) == 1


def test_psstn_sets_either_or_both_from_an_accepted_port() -> None:
    latch, d = _n0183()
    assert nmea0183.nav_settings(250, None) == "$PSSTN,250,*" + f"{nmea0183.checksum('PSSTN,250,'):02X}"
    d.feed(nmea0183.nav_settings(250, 600), "udp:127.0.0.1:9")  # not accepted
    assert not latch.commands and latch.ignored["n0183.PSSTN"] == 1
    bad_number = "$PSSTN,abc,*" + f"{nmea0183.checksum('PSSTN,abc,'):02X}"
    one_field = "$PSSTN,250*" + f"{nmea0183.checksum('PSSTN,250'):02X}"
    for line in (nmea0183.nav_settings(250, 600), nmea0183.nav_settings(None, 0),
                 nmea0183.nav_settings(5, None), nmea0183.nav_settings(None, 20000), bad_number, one_field):
        d.feed(line, "local:panel")
    assert list(latch.commands) == [(Codes.SET_XTE_LIMIT, 250), (Codes.SET_LOOKAHEAD, 600),
                                    (Codes.SET_LOOKAHEAD, 0)]
    assert latch.drops["command.range"] == 2 and latch.drops["n0183.fields"] == 2


def test_the_core_takes_them_and_reports_them() -> None:
    d = design_for("linearized")
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    reset(cfg, st, 0)
    latch, drv = _n2k()
    drv.feed(proprietary.COMMAND_PGN, 30, proprietary.encode_command(proprietary.CMD_SET_XTE_LIMIT, 120))
    drv.feed(proprietary.COMMAND_PGN, 30, proprietary.encode_command(proprietary.CMD_SET_LOOKAHEAD, 900))
    for _ in range(3):
        latch.fill(inp)
        step(cfg, st, inp, out)
    assert (out.xte_limit, out.lookahead) == (120, 900)


class _Node:
    def __init__(self) -> None:
        self.sent: list[tuple[int, bytes]] = []

    def send_payload(self, pgn: int, payload: bytes, prio: int = 6) -> bool:
        self.sent.append((pgn, payload))
        return True


class _Port:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def write_line(self, line: str) -> None:
        self.lines.append(line)


def test_the_bridge_panel_sends_them_over_either_wiring() -> None:
    from bus.devices.panel import BridgePanel

    p = BridgePanel.__new__(BridgePanel)  # the sending half alone (no bus, no claim)
    p.node, p.port, p.via, p.sent, p._pressed = _Node(), _Port(), "n2k", 0, False
    assert p.set_xte_limit(150.0) and p.set_lookahead(0)
    assert [proprietary.decode_command(b) for _, b in p.node.sent] == [(4, 150), (5, 0)]
    p.via = "n0183"
    assert p.set_lookahead(1200.4)
    assert p.port.lines == [nmea0183.nav_settings(None, 1200)]
    for bad in (5.0, 20000.0, float("nan")):
        with pytest.raises(ValueError):
            p.set_xte_limit(bad)
    with pytest.raises(ValueError):
        p.set_lookahead(3.0)
