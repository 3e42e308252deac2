"""The stand with `autopilot run` in its own process over Zenoh, for the hostile fault tests.

Over a real transport only the lockstep handshake is synchronous: the plant sends System Time 126992 and
waits for the autopilot's 127245. The bridge panel's commands and the autopilot's status frames (127237,
65300) travel on the panel's handle, which had no ordering with that handshake while it had a Zenoh session
of its own (since issue 14 item 9 the handles of a process share one session), and a tick takes
a few milliseconds of wall time. Under load (the 2-core machine at load 7-13) the panel's view was seen to
lag the lockstep by up to 9 ticks, so that a test reading `snapshot()` a fixed number of ticks after a
command saw a stale mode (the gear-stuck-over-Zenoh flake: "assert 0 == 1" in `_engage`, the engage
accepted but its AUTO status not yet delivered). Two fixes here, neither loosening a check:

* `ZenohStand.tick()` ends with a barrier: the panel has received every 127245 the plant received from the
  autopilot (counted by NAME-resolved source on both sides), so the snapshot holds every status frame the
  autopilot sent before its answer of the previous step. Bounded (`SYNC_WALL` s); a timeout is counted in
  `sync_timeouts`, and the tick fails with both counts.
* `introduce_panel()`: the panel's address claim is on the wire (answered to a 60928 request) before its
  first command, on the same Zenoh publisher, so the autopilot's command policy (by NAME) knows the panel
  when the command arrives; before, the first ENGAGE was often dropped as "no claim seen".
"""

from __future__ import annotations

import math
import socket
import time
from collections import deque
from pathlib import Path
from typing import Any

import can

from firmware.core import io as core_io
from plant_emulator.session import AnswerCounter
from stand.rig import Stand, StandConfig
from tests.hostile.test_hostile_faults import TS, _free_port, _run_checked

SYNC_WALL = 10.0  # wall s the barrier waits for the panel's copy of the autopilot's frames
# wall s the plant waits for an answer when no fault is on: long, but well below the stand's `autopilot run
# --idle-timeout` (stand.rig.STAND_IDLE_TIMEOUT_S), past which an autopilot without System Time stops
GENEROUS = 4.0


class ZenohStand(Stand):
    """`Stand` with an external autopilot, its panel view synchronised with the lockstep (module doc)."""

    def __init__(self, config: StandConfig) -> None:
        super().__init__(config)
        assert self.autopilot is None, "ZenohStand is for an external autopilot"
        self.sync_timeouts = 0
        self.sync_wall = SYNC_WALL
        self._panel_seen = AnswerCounter(self.panel.autopilot_address)
        self.panel.node.listeners.append(self._panel_seen)
        self._plant_seen = AnswerCounter(  # the current plant node (a restart replaces it)
            lambda: self.plant_node.gear.address_of(self.plant_node.autopilot_name))
        self.watch_plant()
        self.introduce_panel()

    def watch_plant(self) -> None:
        """Count what the (current) plant's gear receives from the autopilot (call after replacing it)."""
        gear = self.plant_node.gear
        if self._plant_seen not in gear.listeners:
            gear.listeners.append(self._plant_seen)

    def introduce_panel(self) -> None:
        """The panel's address claim on the wire now that the autopilot listens (the plant has its claim):
        the gear's request for claims is handed to the panel's node at once (the same 59904 frame the bus
        brings it a moment later), so its answer leaves before any command the panel sends next. Waiting
        for the counter of answered requests instead was fooled by the answer to a request of the boot."""
        n = self.panel.node.counters["requests_answered"]
        self.plant_node.request_claims()
        request = can.Message(arbitration_id=0x18EAFF00 | self.plant_node.gear.address, is_extended_id=True,
                              data=(60928).to_bytes(3, "little"))
        self.panel.node.feed(deque([request]))
        assert self.panel.node.counters["requests_answered"] == n + 1, "the panel did not answer"

    def sync(self) -> None:
        """Wait until the panel has seen what the plant has seen of the autopilot's answers."""
        bus = self.buses.get("plant")
        target = self._plant_seen.n
        if bus is not None and bus.direction in ("rx", "both"):
            target -= bus.counters["duplicated"]  # duplicates made on the plant's receive side
        if self._panel_seen.n >= target:
            return
        deadline = time.monotonic() + self.sync_wall
        while self._panel_seen.n < target:
            if time.monotonic() > deadline:
                self.sync_timeouts += 1
                raise AssertionError(
                    f"the panel's view fell behind: it saw {self._panel_seen.n} answers from the autopilot "
                    f"(at {sorted(self._panel_seen.addresses)}), the plant {target} "
                    f"(from {sorted(self._plant_seen.addresses)})")
            self.panel.service(0.005)

    def tick(self) -> None:
        super().tick()
        self.sync()


def answer_outstanding(s: Stand, wall: float = 0.3) -> bool:
    """After the last tick: does an answer from the autopilot still arrive? In step, none can (no System Time
    is out); a plant running a tick ahead of the autopilot (it closed each tick with the answer of the one
    before) finds the last answer still on its way."""
    pn = s.plant_node
    pn.answered = False
    deadline = time.monotonic() + wall
    while time.monotonic() < deadline and not pn.answered:
        pn.dispatch(0.02)
    return pn.answered


def zenoh_stand(tmp_path: Path, seed: int, **kw: Any) -> ZenohStand:
    zport, uport = _free_port(socket.SOCK_STREAM), _free_port(socket.SOCK_DGRAM)
    # generous: a slow answer on a loaded machine must not pass for a lost one (a missed tick whose answer
    # comes later knocked the lockstep a tick off: docs/hil.md, findings); bus faults shorten it meanwhile
    kw.setdefault("answer_timeout", GENEROUS)
    return ZenohStand(StandConfig(plant="paper", ts=TS, seed=seed, can=f"zenoh:tcp/127.0.0.1:{zport}",
                                  nmea=f"udp:127.0.0.1:{uport}", run_dir=tmp_path, **kw))


def engage(s: Stand, orders: list[float], alarms: list[int], max_s: float = 10.0) -> int:
    """Engage with one press and tick until the panel shows AUTO (the command reaches the autopilot on the
    panel's link, which has no ordering with the ticks). Returns the ticks it took."""
    _run_checked(s, 1.0, orders, alarms)
    s.panel.engage()
    for n in range(1, int(max_s / TS) + 1):
        _run_checked(s, TS, orders, alarms)
        if s.snapshot()["mode"] == core_io.MODE_AUTO:
            return n
    pn = s.plant_node
    raise AssertionError(f"not in AUTO {max_s:g} s after ENGAGE: {s.snapshot()}; panel: {s.panel.sent} sent, "
                         f"{s.panel.ext_frames} status frames, autopilot at {s.panel.autopilot_address()}; "
                         f"plant: {pn.counters}, autopilot at {pn.autopilot_address()}")


def heading_err(s: Stand, target: float) -> float:
    return abs((s.plant.state.heading - target + math.pi) % (2 * math.pi) - math.pi)
