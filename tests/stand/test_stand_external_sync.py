"""The stand with `autopilot run` in its own process, over Zenoh, kept in step with the lockstep
(plant_emulator/session.py): the panel's commands land on the tick after they are given, as in the embedded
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


def _stand(run_dir: Path, external: bool) -> Stand:
    kw: dict = {}
    if external:
        # port 0: the stand's session listens on a port the system picks (no window in which another
        # process can take a port chosen beforehand) and the autopilot is told the one it got
        kw = {"can": "zenoh:tcp/127.0.0.1:0",
              "nmea": f"udp:127.0.0.1:{_free(socket.SOCK_DGRAM)}", "answer_timeout": 2.0}
    return Stand(StandConfig(plant="paper", ts=0.5, seed=3, run_dir=run_dir, **kw))


def _run(run_dir: Path, external: bool) -> tuple[list[tuple[float, float]], list[int], dict]:
    s = _stand(run_dir, external)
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
    assert counters["plant"]["missed_ticks"] == 0, counters["plant"]
    assert counters["sync"]["status_waits"] + counters["sync"]["command_waits"] > 0
    # the engage is taken at the first press, and the panel's view shows it at the latest one tick on
    assert modes_e[-1] == core_io.MODE_AUTO and modes_z[-1] == core_io.MODE_AUTO, (modes_e, modes_z)
    # every rudder order the gear received and every heading: equal to the embedded stand's
    assert zenoh == embedded
    assert max(abs(o) for o, _ in zenoh) > math.radians(1.0)  # the course change did move the rudder


def _commands_every_tick(run_dir: Path, external: bool, n: int) -> tuple[list[float], dict]:
    s = _stand(run_dir, external)
    orders: list[float] = []
    try:
        s.run(1.0)
        s.panel.engage()
        s.tick()
        for k in range(n):
            # a new heading to steer on every tick: each must be taken on the tick after it is given
            s.panel.set_heading(math.radians(10.0 + (k % 7) * 5.0 - (k % 2) * 12.0))
            s.tick()
            orders.append(round(s.plant_node.order or 0.0, 7))  # the order the gear took this tick
        counters = s.counters()
    finally:
        s.close()
    return orders, counters


def test_a_command_on_every_tick_lands_on_that_tick_over_zenoh(tmp_path):
    """The lockstep flake (issue 14 item 9): with a Zenoh session per handle, the panel's command could
    reach the autopilot after the plant's System Time of its tick (2-5 % of the commands; this test gives
    100, so it failed most times): the orders then differ from the embedded stand's from that tick on. On the
    process's one session the command leaves before the System Time, every time."""
    embedded, _ = _commands_every_tick(tmp_path / "e", external=False, n=100)
    zenoh, counters = _commands_every_tick(tmp_path / "z", external=True, n=100)
    assert counters["sync"]["timeouts"] == 0 and counters["plant"]["missed_ticks"] == 0, counters
    first = next((k for k, (a, b) in enumerate(zip(embedded, zenoh, strict=True)) if a != b), None)
    assert first is None, f"tick {first}: order {zenoh[first]} over Zenoh, {embedded[first]} embedded"
    assert len(set(embedded)) > 10  # the commands did move the rudder


def test_a_stall_of_the_stand_between_two_ticks_does_not_stop_its_autopilot_process(tmp_path):
    """On a loaded machine the stand's process can stall for seconds between two ticks (CI at load 13: the
    autopilot process stopped by its idle timeout of 5 s after the first tick, its summary counting one tick
    and every later tick waiting out the answer timeout). The stand's autopilot process must outlast such a
    stall: it is stopped by the stand at close, not by a wait just above the answer timeout."""
    import time

    s = _stand(tmp_path / "z", external=True)
    try:
        s.run(1.0)
        time.sleep(7.0)  # the stall: longer than the old idle timeout of max(5, 2 x answer timeout + 1) s
        s.run(2.0)
        counters = s.counters()
    finally:
        summary = s.close()
    assert counters["plant"]["missed_ticks"] == 0, counters["plant"]
    assert summary is not None and summary["ticks"] >= 6, summary  # ts 0.5: 2 + 4 System Times, all taken
