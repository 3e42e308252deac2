"""The stand with `autopilot run` in its own process, over Zenoh, kept in step with the lockstep
(stand/external_sync.py): the panel's commands land on the tick after they are given, as in the embedded
stand, so the rudder orders equal the embedded stand's, and the panel's view follows the ticks."""

from __future__ import annotations

import math
import socket
from pathlib import Path

from firmware.core import io as core_io
from stand.rig import Stand, StandConfig


def _free(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as so:
        so.bind(("127.0.0.1", 0))
        return so.getsockname()[1]


def _run(run_dir: Path, external: bool) -> tuple[list[tuple[float, float]], list[int], dict]:
    kw: dict = {}
    if external:
        kw = {"can": f"zenoh:tcp/127.0.0.1:{_free(socket.SOCK_STREAM)}",
              "nmea": f"udp:127.0.0.1:{_free(socket.SOCK_DGRAM)}", "answer_timeout": 2.0}
    s = Stand(StandConfig(plant="paper", ts=0.5, seed=3, run_dir=run_dir, **kw))
    trace: list[tuple[float, float]] = []
    modes: list[int] = []
    try:
        s.run(1.0)
        s.panel.engage()  # once: the first press must count
        s.tick()
        modes.append(s.snapshot()["mode"])
        s.tick()
        modes.append(s.snapshot()["mode"])
        s.panel.set_heading(math.radians(30.0))
        for _ in range(160):
            s.tick()
            snap = s.snapshot()
            trace.append((round(snap["rudder_order"] or 0.0, 6), round(snap["heading"], 6)))
        counters = s.counters()
    finally:
        s.close()
    return trace, modes, counters


def test_commands_land_on_the_same_tick_as_in_the_embedded_stand(tmp_path):
    embedded, modes_e, _ = _run(tmp_path / "e", external=False)
    zenoh, modes_z, counters = _run(tmp_path / "z", external=True)
    assert counters["sync"]["timeouts"] == 0, counters["sync"]
    assert counters["sync"]["status_waits"] + counters["sync"]["command_waits"] > 0
    # the engage is taken at the first press, and the panel's view shows it at the latest one tick on
    assert modes_e[-1] == core_io.MODE_AUTO and modes_z[-1] == core_io.MODE_AUTO, (modes_e, modes_z)
    # every rudder order the gear received and every heading: equal to the embedded stand's
    assert zenoh == embedded
    assert max(abs(o) for o, _ in zenoh) > math.radians(1.0)  # the course change did move the rudder
