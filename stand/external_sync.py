"""Keeping the stand process in step with an autopilot in its own process (lockstep over real transports).

Over a real transport only the lockstep handshake is synchronous: the plant sends System Time 126992 and
waits for the autopilot's 127245. The bridge panel is a third device on its own bus handle: its commands
and the autopilot's status frames (127237, 65300) are not ordered against that handshake. Without help a
command can reach the autopilot a tick later than in the embedded stand, and the panel's view (what
`Stand.snapshot()` reports and the navigator acts on) can lag the lockstep by several ticks under load.
Two waits close the gap, both bounded in wall time and counted:

* before a tick (`before_tick`): the panel's frames sent since the last tick have come back on the plant's
  handle (they are on the bus, ahead of the tick's System Time), as `ship-plant run` does for its timeline;
* after a tick (`after_tick`): the panel has seen every 127245 from the autopilot that the plant's gear has
  seen, so every status frame the autopilot sent before its answer is in the panel's view.

While a bus fault is on, frames may be lost or doubled on purpose: the waits are skipped, and the first
wait after the fault that runs out re-bases the counts (`timeouts` counts it, once).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import can

from bus.echo import EchoWatch
from bus.n2k import ids

PGN_RUDDER = 127245


class AnswerCounter(can.Listener):
    """Counts the autopilot's 127245 frames a node sees, from every address its NAME has held there
    (`address()`, resolved at each frame), so that two nodes count the same frames across an address-claim
    conflict."""

    def __init__(self, address: Callable[[], int | None]) -> None:
        self.address = address
        self.addresses: set[int] = set()
        self.n = 0

    def on_message_received(self, msg: can.Message) -> None:
        aid = msg.arbitration_id
        if ids.pgn_of(aid) == PGN_RUDDER:
            a = self.address()
            if a is not None:
                self.addresses.add(a)
            if aid & 0xFF in self.addresses:
                self.n += 1


class ExternalSync:
    """The two waits of the module doc, for `stand.rig.Stand` with an autopilot process."""

    def __init__(self, stand: Any, wall: float) -> None:
        self.stand = stand
        self.wall = wall
        self.pending = EchoWatch()  # the panel's frames not yet back on the plant's handle
        self.panel_seen = AnswerCounter(stand.panel.autopilot_address)
        stand.panel.node.listeners.append(self.panel_seen)
        # the current plant node's gear (a plant restart replaces the node: `after_tick` follows it)
        self.plant_seen = AnswerCounter(
            lambda: stand.plant_node.gear.address_of(stand.plant_node.autopilot_name))
        stand.plant_node.gear.listeners.append(self.plant_seen)
        self.offset = 0  # plant_seen - panel_seen that counts as caught up (re-based after a fault)
        self.command_waits = 0
        self.status_waits = 0
        self.timeouts = 0

    # ---- hooks on the two handles ---------------------------------------------------------------------
    def panel_sent(self, msg: can.Message) -> None:
        self.pending.sent(msg)

    def plant_received(self, msg: can.Message) -> None:
        self.pending.seen(msg)

    # ---- the waits ------------------------------------------------------------------------------------
    def _faulty(self) -> bool:
        return any(b.active or b._tx_delayed or b._rx_delayed for b in self.stand.buses.values())

    def before_tick(self) -> None:
        if not self.pending:
            return
        if self._faulty():
            self.pending.clear()
            return
        self.command_waits += 1
        pn = self.stand.plant_node
        deadline = time.monotonic() + self.wall
        while self.pending and time.monotonic() < deadline:
            pn.dispatch(0.005)
        if self.pending:
            self.timeouts += 1
            self.pending.clear()

    def after_tick(self) -> None:
        listeners = self.stand.plant_node.gear.listeners
        if self.plant_seen not in listeners:
            listeners.append(self.plant_seen)
        if self._faulty():
            self.offset = -1  # re-base after the fault
            return
        target = self.plant_seen.n - max(self.offset, 0)
        if self.panel_seen.n >= target:
            if self.offset < 0:
                self.offset = 0
            return
        self.status_waits += 1
        panel = self.stand.panel
        deadline = time.monotonic() + self.wall
        while self.panel_seen.n < target and time.monotonic() < deadline:
            panel.service(0.005)
        if self.panel_seen.n < target:
            self.timeouts += 1
            self.offset = self.plant_seen.n - self.panel_seen.n
        elif self.offset < 0:
            self.offset = 0

    def counters(self) -> dict[str, int]:
        return {"command_waits": self.command_waits, "status_waits": self.status_waits,
                "timeouts": self.timeouts}
