"""Two processes: the stand (plant node, panel) here, `autopilot run` as its own process, over Zenoh
(CAN) and UDP (NMEA 0183), lockstep with the $PSSTK tick marker. Short, with timeouts."""

from __future__ import annotations

import math
import socket

from bus.logfiles import log_path
from firmware.core import io as core_io
from stand.rig import Stand, StandConfig


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_two_processes_over_zenoh_lockstep(tmp_path):
    zport, uport = free_port(), free_port(socket.SOCK_DGRAM)
    s = Stand(StandConfig(plant="paper", can=f"zenoh:tcp/127.0.0.1:{zport}", nmea=f"udp:127.0.0.1:{uport}",
                          run_dir=tmp_path, answer_timeout=10.0))
    try:
        assert s.autopilot is None  # the autopilot is the other process
        s.run(1.0)
        s.panel.engage()
        s.run(1.0)
        s.panel.set_heading(math.radians(3))
        s.run(8.0)
        snap = s.snapshot()
        c = s.counters()
    finally:
        summary = s.close()
    assert c["plant"]["missed_ticks"] == 0
    assert c["plant"]["orders"] > 50
    assert snap["mode"] in (core_io.MODE_AUTO, core_io.MODE_TURN)
    assert abs(snap["heading_to_steer"] - math.radians(3)) < 1e-3
    assert summary is not None and summary["ticks"] == c["plant"]["ticks"]
    assert summary["marker_waits_failed"] == 0
    assert summary["hal"]["accepted"]["heading"] == summary["ticks"]  # every tick's HDT in before its step
    assert log_path(tmp_path / "candump.log").stat().st_size > 0


def test_external_autopilot_all_n2k_needs_no_nmea_port():
    zport = free_port()
    s = Stand(StandConfig(plant="paper", can=f"zenoh:tcp/127.0.0.1:{zport}", wiring="n2k",
                          answer_timeout=10.0))
    try:
        s.run(1.0)
        s.panel.engage()
        s.run(2.0)
        c = s.counters()
        snap = s.snapshot()
    finally:
        summary = s.close()
    assert c["plant"]["missed_ticks"] == 0 and c["plant"]["sentences_out"] == 0
    assert snap["mode"] == core_io.MODE_AUTO
    assert summary["hal"]["accepted"]["heading"] == summary["ticks"]


def test_external_autopilot_with_local_nmea_and_0183_wiring_is_refused():
    import pytest

    from stand.rig import StandError

    with pytest.raises(StandError):
        Stand(StandConfig(plant="paper", can=f"zenoh:tcp/127.0.0.1:{free_port()}", nmea="local"))
