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
