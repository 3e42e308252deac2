"""The rig's ports for a chart plotter outside the stand (issue 19, Signal K): `StandConfig.gnss_port` gets a
copy of the plant's GNSS sentences, `StandConfig.nav_port` is one more NMEA 0183 port of the autopilot whose
track sentences reach its HAL (tests/nodes/test_signalk.py closes the loop through a real server)."""

from __future__ import annotations

import math
import os

import pytest

from bus import nmea0183
from bus.transports.nmea_ports import open_line_port
from stand.rig import Stand, StandConfig, StandError


def test_gnss_copy_and_nav_port_reach_the_outside_and_the_hal(tmp_path):  # type: ignore[no-untyped-def]
    gname, nname = f"gnss-{os.getpid()}", f"nav-{os.getpid()}"
    outside = open_line_port(f"local:{gname}")  # the plotter's GNSS input
    plotter = open_line_port(f"local:{nname}")  # the plotter's NMEA 0183 output
    stand = Stand(StandConfig(lat=38.0, lon=5.0, heading=math.pi / 2, gnss_port=f"local:{gname}",
                              nav_port=f"local:{nname}", run_dir=tmp_path))
    try:
        for _ in range(25):
            stand.tick()
        kinds = {line[3:6] for line in outside.read_lines()}
        assert {"RMC", "GGA"} <= kinds and not kinds & {"HDT", "VHW", "ROT", "THS"}, kinds
        before = stand.autopilot.latch.accepted["xte"]
        plotter.write_line(nmea0183.xte(-120.0))
        stand.tick()
        assert stand.autopilot.latch.accepted["xte"] == before + 1
        assert stand.autopilot.latch.xte == pytest.approx(-12000, abs=100)  # 0.001 NM on the wire
    finally:
        stand.close()
        outside.close()
        plotter.close()
    log = (tmp_path / "nmea0183.log.gz")
    assert log.is_file()


def test_gnss_copy_needs_the_nmea0183_wiring():
    with pytest.raises(StandError, match="gnss_port"):
        Stand(StandConfig(wiring="n2k", gnss_port="local:nowhere"))


def test_nav_alarm_bits_reach_the_panel_over_65302(tmp_path):  # type: ignore[no-untyped-def]
    """NAV mode's alarms are bits 8-13: 65300's 8-bit alarm bytes cannot hold them, 65302 does. The plotter
    falls silent in NAV: position lost (bit 10): the autopilot back in heading mode and the panel, reading
    the bus only, sees the alarm unacknowledged (before 65302 it saw nothing)."""
    from firmware.core import io as core_io

    nname = f"nav2-{os.getpid()}"
    plotter = open_line_port(f"local:{nname}")
    stand = Stand(StandConfig(lat=38.0, lon=5.0, heading=math.pi / 2, nav_port=f"local:{nname}",
                              run_dir=tmp_path))
    try:
        def feed() -> None:
            plotter.write_line(nmea0183.xte(-20.0))
            plotter.write_line(nmea0183.rmb(-20.0, origin_id="A", dest_id="B", dest_lat=38.0, dest_lon=5.2,
                                            range_m=17_000.0, bearing_to_dest=math.pi / 2,
                                            closing_velocity=7.0, arrived=False))

        stand.panel.engage()
        for _ in range(20):
            feed()
            stand.tick()
        stand.panel.track()
        for _ in range(30):
            feed()
            stand.tick()
        assert stand.snapshot()["mode"] == core_io.MODE_NAV
        for _ in range(80):  # 8 s without the plotter (the position-lost timeout is 5 s)
            stand.tick()
        snap = stand.snapshot()
        assert snap["mode"] in (core_io.MODE_AUTO, core_io.MODE_TURN)  # heading mode again
        assert stand.autopilot.out.alarms_unacked & core_io.ALARM_POSITION_LOST
        assert snap["alarms_unacked"] & core_io.ALARM_POSITION_LOST, snap
        stand.panel.ack()
        for _ in range(10):
            stand.tick()
        assert not stand.snapshot()["alarms_unacked"] & core_io.ALARM_POSITION_LOST
    finally:
        stand.close()
        plotter.close()
