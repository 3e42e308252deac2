"""`PlantSession`: the plant side of a run, for `ship-plant run` and for the stand (embedded or external).

The plant node is the lockstep time master; beside it a bridge panel may run in the same process, on its
own handle of the same bus (`bus.devices.panel.BridgePanel`). What both hosts need, owned once here:

* **boot** (`boot`): every device's address claim at t = -0.5 s, 0.5 s of simulated time for the claims
  (five 0.1 s steps), System Time at 0, a request for claims (the gear learns where the autopilot is);
  with an autopilot in another process, then: the autopilot found (requests every 0.2 s wall, a deadline,
  its process watched) and seen by the panel too, and the panel's claim heard once more by an autopilot
  that now listens (it takes commands by the panel's NAME).
* **the panel's settle** (`settle`, before a tick): the panel's frames sent since the last tick are back on
  the plant's handle (`bus.echo.EchoWatch`, noted by the panel's `ObservedBus`, ticked off by the plant's),
  so that they are on the bus ahead of the tick's System Time: the same commands land on the same tick.
* **the panel's view** (`catch_up`, after a tick, when `status_sync`): the panel has seen every 127245 from
  the autopilot that the plant's gear has seen, so every status frame the autopilot sent before its answer
  is in the panel's view (what `Stand.snapshot()` reports and the navigator acts on).

Both waits are bounded in wall time and counted. While a bus fault is on (`faulty()`), frames may be lost or
doubled on purpose: the waits are skipped, and the first wait after the fault that runs out re-bases the
counts (`timeouts` counts it, once).

The settle makes the panel's frames *arrive* at the plant's handle before the tick; that they also *reach the
autopilot* before the tick's System Time is the transport's part: over Zenoh the two handles share the
process's one session (`bus.transports.zenoh_config.acquire_session`), so what they send leaves in one
order. With a session per handle the panel's frames went through the router, and the plant's System Time,
sent after them, could overtake them (2.5 % of the commands under load: the lockstep flake of issue 14 item
9, docs/transports.md "One session per process").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import can

from bus.echo import EchoWatch
from bus.n2k import ids

from .node import PlantNode

PGN_RUDDER = 127245
BOOT_STEPS = 5  # 0.1 s each, from -0.5 s
REQUEST_EVERY = 0.2  # wall s between requests for claims while the autopilot is looked for


class SessionError(RuntimeError):
    """A boot that did not complete: `reason` is `no_autopilot`, `panel_blind` or `process_exited`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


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


class PlantSession:
    """The plant node, an optional bridge panel, their boot and the lockstep waits (module doc).

    `pending`: the `EchoWatch` the panel's handle notes its frames in and the plant's ticks them off;
    `wall`: the wall s each wait may last; `on_time(t)`: told each simulated time the boot sets (the stand's
    clock); `services`: called with the panel and the plant at each service round (an in-process
    autopilot's `service(0.0)`), `starts`: started after the plant and the panel (in that order: the claims'
    order on the bus); `faulty()`: a bus fault is on; `status_sync`: `catch_up` keeps the panel's view."""

    def __init__(self, node: PlantNode, panel: Any = None, *, pending: EchoWatch | None = None,
                 wall: float = 1.0, on_time: Callable[[float], None] | None = None,
                 services: Sequence[Callable[[float], Any]] = (), starts: Sequence[Callable[[], Any]] = (),
                 faulty: Callable[[], bool] | None = None, status_sync: bool = False) -> None:
        self.node = node
        self.panel = panel
        self.pending = pending if pending is not None else EchoWatch()
        self.wall = wall
        self.on_time = on_time
        self.services = list(services)
        self.starts = list(starts)
        self.faulty = faulty or (lambda: False)
        self.command_waits = 0  # settle waits
        self.status_waits = 0
        self.timeouts = 0
        self.settle_timeouts = 0
        self.panel_seen: AnswerCounter | None = None
        self.plant_seen: AnswerCounter | None = None
        self.offset = 0  # plant_seen - panel_seen that counts as caught up (re-based after a fault)
        if status_sync and panel is not None:
            self.panel_seen = AnswerCounter(panel.autopilot_address)
            panel.node.listeners.append(self.panel_seen)
            self.plant_seen = AnswerCounter(lambda: self.node.gear.address_of(self.node.autopilot_name))
            self.node.gear.listeners.append(self.plant_seen)

    # ---- servicing --------------------------------------------------------------------------------------
    def service(self, timeout: float = 0.0) -> None:
        """One round: the in-process services, the panel, then the plant's dispatcher (up to `timeout`)."""
        for s in self.services:
            s(0.0)
        if self.panel is not None:
            self.panel.service(0.0)
        self.node.dispatch(timeout)

    def _set_time(self, t: float) -> None:
        self.node.sim_t = t
        if self.on_time is not None:
            self.on_time(t)

    def found(self) -> bool:
        """The plant's gear knows the autopilot's address, and so does the panel (if any)."""
        return self.node.autopilot_address() is not None and (
            self.panel is None or self.panel.autopilot_address() is not None)

    # ---- boot -------------------------------------------------------------------------------------------
    def start(self) -> None:
        """The address claims: the plant's devices, the panel, then `starts`."""
        self.node.start()
        if self.panel is not None:
            self.panel.start()
        for s in self.starts:
            s()

    def boot(self, *, external: bool = False, deadline: float = 30.0,
             exited: Callable[[], int | None] | None = None, stop: Callable[[], bool] | None = None,
             panel_claim_wait: float = 2.0) -> bool:
        """Claims at -0.5 s, 0.5 s of simulated time, System Time at 0, a request for claims (module doc).
        `external`: the autopilot is another process: look for it for up to `deadline` wall s (`exited()`
        its return code once it has stopped), then have it hear the panel's claim. False when `stop()` asked
        to stop; SessionError when the autopilot was not found."""
        t = -0.5
        self._set_time(t)
        self.start()
        for _ in range(BOOT_STEPS):
            self.service()
            t = round(t + 0.1, 9)
            self._set_time(t)
        self._set_time(0.0)
        self.service()
        self.node.request_claims()
        self.service()
        if not external:
            if self.node.autopilot_address() is None:
                raise SessionError("no_autopilot", "the autopilot did not claim an address")
            return True
        give_up = time.monotonic() + deadline
        last = 0.0
        while not self.found():
            if stop is not None and stop():
                return False
            if time.monotonic() > give_up:
                if self.node.autopilot_address() is not None:
                    raise SessionError("panel_blind", "the bridge panel did not see the autopilot's "
                                                      f"address claim within {deadline:g} s")
                raise SessionError("no_autopilot", f"the autopilot did not claim an address within "
                                                   f"{deadline:g} s")
            rc = exited() if exited is not None else None
            if rc is not None:
                raise SessionError("process_exited", f"the autopilot process exited with {rc}")
            if time.monotonic() - last > REQUEST_EVERY:
                self.node.request_claims()
                last = time.monotonic()
            self.service(0.02)
        if self.panel is not None:
            # the autopilot takes commands by the panel's NAME: it must hear the panel's claim now that it
            # listens (the panel may have answered the boot's requests before the process was up); the
            # first tick's settle waits until that claim is on the bus
            answered = self.panel.node.counters["requests_answered"]
            self.node.request_claims()
            until = time.monotonic() + panel_claim_wait
            while self.panel.node.counters["requests_answered"] == answered and time.monotonic() < until:
                self.service(0.01)
        return True

    # ---- the lockstep waits -------------------------------------------------------------------------------
    def settle(self) -> None:
        """Before a tick: wait (at most `wall`) until the panel's frames are back on the plant's handle."""
        if not self.pending:
            return
        if self.faulty():
            self.pending.clear()
            return
        self.command_waits += 1
        node = self.node
        deadline = time.monotonic() + self.wall
        while self.pending and time.monotonic() < deadline:
            node.dispatch(0.005)
        if self.pending:
            self.timeouts += 1
            self.settle_timeouts += 1
            self.pending.clear()

    def catch_up(self) -> None:
        """After a tick (`status_sync`): wait (at most `wall`) until the panel has seen every answer of the
        autopilot that the plant's gear has seen."""
        panel_seen, plant_seen = self.panel_seen, self.plant_seen
        if panel_seen is None or plant_seen is None:
            return
        listeners = self.node.gear.listeners
        if plant_seen not in listeners:  # a new plant node
            listeners.append(plant_seen)
        if self.faulty():
            self.offset = -1  # re-base after the fault
            return
        target = plant_seen.n - max(self.offset, 0)
        if panel_seen.n >= target:
            if self.offset < 0:
                self.offset = 0
            return
        self.status_waits += 1
        panel = self.panel
        deadline = time.monotonic() + self.wall
        while panel_seen.n < target and time.monotonic() < deadline:
            panel.service(0.005)
        if panel_seen.n < target:
            self.timeouts += 1
            self.offset = plant_seen.n - panel_seen.n
        elif self.offset < 0:
            self.offset = 0

    def counters(self) -> dict[str, int]:
        return {"command_waits": self.command_waits, "status_waits": self.status_waits,
                "timeouts": self.timeouts}
