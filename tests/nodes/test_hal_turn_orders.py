"""Issue 12's turn orders in the HAL: 127237's and HTC's commanded rudder direction, turn mode, radius and
rate of turn decoded into core commands, with the HAL's validation (n/a = no change; error, reserved, out of
range, NaN dropped and counted; the frame's other fields still apply)."""

from __future__ import annotations

import math

import pytest
from test_nodes_hal import drv, n2k, nmea

from bus.n2k.pgns import encode_raw
from firmware.core import io as core_io
from firmware.hal import wire
from firmware.node import Codes

HDG = 31416 + 5000


def _feed(**fields: int) -> tuple[list[tuple[int, int]], dict[str, int]]:
    latch, d = n2k()
    d.feed(127237, 30, encode_raw(127237, fields))
    return list(latch.commands), dict(latch.drops)


def test_hal_bounds_are_the_cores() -> None:
    from bus.devices import panel

    assert (wire.RADIUS_MIN, wire.RADIUS_MAX) == (core_io.RADIUS_MIN, core_io.RADIUS_MAX)
    assert (panel.RADIUS_MIN_M, panel.RADIUS_MAX_M) == (core_io.RADIUS_MIN, core_io.RADIUS_MAX)
    assert wire.ROT_ORDER_SCALE == 1000


@pytest.mark.parametrize(("dirn", "cmd"), [(1, Codes.SET_HEADING_STBD), (2, Codes.SET_HEADING_PORT),
                                           (0, Codes.SET_HEADING), (7, Codes.SET_HEADING)])
def test_127237_heading_with_direction(dirn: int, cmd: int) -> None:
    cmds, drops = _feed(headingToSteerCourse=HDG, commandedRudderDirection=dirn)
    assert cmds == [(cmd, HDG)] and not drops


@pytest.mark.parametrize("dirn", [3, 4, 5, 6])
def test_127237_undefined_direction_drops_the_heading(dirn: int) -> None:
    cmds, drops = _feed(headingToSteerCourse=HDG, commandedRudderDirection=dirn, rudderLimit=3000)
    assert cmds == [(Codes.SET_RUDDER_LIMIT, 3000)] and drops == {"command.range": 1}


def test_127237_engage_radius_turn_to_port_in_one_frame() -> None:
    cmds, drops = _feed(steeringMode=3, turnMode=2, radiusOfTurnOrder=1500, headingToSteerCourse=HDG,
                        commandedRudderDirection=2)
    assert cmds == [(Codes.SET_RADIUS, 1500), (Codes.SET_TURN_MODE, Codes.TURN_RADIUS), (Codes.ENGAGE, 0),
                    (Codes.SET_HEADING_PORT, HDG)]
    assert not drops


def test_127237_rate_turn_mode() -> None:
    cmds, drops = _feed(turnMode=1, rateOfTurnOrder=-559)  # 1 deg/s (magnitude)
    assert cmds == [(Codes.SET_ROT, 559000), (Codes.SET_TURN_MODE, Codes.TURN_RATE)] and not drops


@pytest.mark.parametrize(("fields", "key"), [
    ({"radiusOfTurnOrder": 32766}, "command.range"),  # error
    ({"radiusOfTurnOrder": 32765}, "command.range"),  # reserved
    ({"radiusOfTurnOrder": 0}, "command.range"),
    ({"radiusOfTurnOrder": 49}, "command.range"),
    ({"radiusOfTurnOrder": 30001}, "command.range"),
    ({"radiusOfTurnOrder": -32768}, "command.range"),
    ({"rateOfTurnOrder": 32766}, "command.range"),
    ({"rateOfTurnOrder": 0}, "command.range"),
    ({"rateOfTurnOrder": 32001}, "command.range"),  # beyond 1 rad/s
    ({"turnMode": 0}, "command.unsupported"),
    ({"turnMode": 3}, "command.range"),
    ({"turnMode": 6}, "command.range"),
    ({"headingToSteerCourse": 62832}, "command.range"),
    ({"headingToSteerCourse": 65534}, "command.range"),
])
def test_127237_hostile_turn_orders_dropped_and_counted(fields: dict[str, int], key: str) -> None:
    cmds, drops = _feed(rudderLimit=2000, **fields)
    assert cmds == [(Codes.SET_RUDDER_LIMIT, 2000)], "the frame's other fields still apply"
    assert drops == {key: 1}


def test_127237_not_available_is_no_change() -> None:
    cmds, drops = _feed()
    assert cmds == [] and drops == {}


def _htc(body: str) -> tuple[list[tuple[int, int]], dict[str, int]]:
    latch, d = drv()
    d.feed(nmea(body), "local:panel")
    return list(latch.commands), dict(latch.drops)


H45 = round(math.radians(45) * 1e4)


@pytest.mark.parametrize(("dirn", "cmd"), [("L", Codes.SET_HEADING_PORT), ("R", Codes.SET_HEADING_STBD),
                                           ("", Codes.SET_HEADING)])
def test_htc_heading_with_direction(dirn: str, cmd: int) -> None:
    cmds, drops = _htc(f"IIHTC,V,,{dirn},,,,,,,45.0,,,T")
    assert cmds == [(cmd, H45)] and not drops


def test_htc_radius_turn_mode_engage_and_direction() -> None:
    cmds, drops = _htc("IIHTC,V,,L,S,R,,,0.810,,45.0,,,T")
    assert cmds == [(Codes.SET_RADIUS, 1500), (Codes.SET_TURN_MODE, Codes.TURN_RADIUS), (Codes.ENGAGE, 0),
                    (Codes.SET_HEADING_PORT, H45)]
    assert not drops


def test_htc_rate_turn_mode() -> None:
    cmds, drops = _htc("IIHTC,V,,,,T,,,,-30.0,,,,T")
    assert cmds == [(Codes.SET_ROT, wire.rot_from_deg_per_min(30.0)), (Codes.SET_TURN_MODE, Codes.TURN_RATE)]
    assert not drops


@pytest.mark.parametrize("body", [
    "IIHTC,V,,,,,15.0,,nan,,,,,T",
    "IIHTC,V,,,,,15.0,,inf,,,,,T",
    "IIHTC,V,,,,,15.0,,-0.5,,,,,T",
    "IIHTC,V,,,,,15.0,,0.01,,,,,T",  # 18.5 m
    "IIHTC,V,,,,,15.0,,20,,,,,T",  # 37 km
    "IIHTC,V,,,,,15.0,,1e308,,,,,T",
    "IIHTC,V,,,,,15.0,,x,,,,,T",
    "IIHTC,V,,,,,15.0,,,nan,,,,T",
    "IIHTC,V,,,,,15.0,,,0,,,,T",
    "IIHTC,V,,,,,15.0,,,1e308,,,,T",
    "IIHTC,V,,,,Q,15.0,,,,,,,T",
    "IIHTC,V,,X,,,15.0,,,,45.0,,,T",
])
def test_htc_hostile_turn_orders_dropped_and_counted(body: str) -> None:
    cmds, drops = _htc(body)
    assert cmds == [(Codes.SET_RUDDER_LIMIT, round(math.radians(15) * 1e4))]
    assert drops == {"command.range": 1}


def test_htc_turn_mode_n_is_no_change() -> None:
    cmds, drops = _htc("IIHTC,V,,,,N,,,,,,,,T")
    assert cmds == [] and drops == {}


def test_bus_builder_direction() -> None:
    from bus import nmea0183

    line = nmea0183.htc(mode="S", turn_mode="R", radius=1500.0, heading_to_steer=math.radians(45),
                        direction="L")
    assert ",L,S,R," in line and ",0.810," in line
    with pytest.raises(ValueError):
        nmea0183.htc(mode=None, direction="port")
