"""The HAL's input latch: the latest valid sample of each sensor and the operator command queue.

Bus drivers (`n0183_in`, `n2k_in`) offer samples here in wire units; `InputLatch` validates them once more
(type, range, sentinels), keeps the latest valid one and raises its `*_fresh` flag; `fill(inputs)` copies
them into the core's `Inputs` record once per tick and lowers the flags. Whatever fails validation is
dropped and counted under `drops[<quantity>.<reason>]` and never reaches the core.

Commands (engage, standby, heading to steer, limits, acknowledge) are queued (bounded, overflow counted) and
handed to the core one per tick, as the core takes one command per step.
"""

from __future__ import annotations

import logging
from collections import Counter, deque
from typing import Any

from firmware.hal import wire

log = logging.getLogger("firmware.hal")

CMD_QUEUE_LEN = 16


class RateLimitedLog:
    """Logs the first few events of each key, then one in every `every` (deterministic, no clock)."""

    def __init__(self, logger: logging.Logger, first: int = 3, every: int = 1000) -> None:
        self.logger = logger
        self.first = first
        self.every = every
        self.seen: Counter[str] = Counter()

    def __call__(self, key: str, msg: str, *args: Any) -> None:
        n = self.seen[key] + 1
        self.seen[key] = n
        if n <= self.first or n % self.every == 0:
            self.logger.warning("%s (%d so far): " + msg, key, n, *args)


class InputLatch:
    """Latest valid sensor samples in wire units, with fresh flags, drop counters and a command queue."""

    __slots__ = (
        "heading", "heading_fresh", "rot", "rot_fresh", "stw", "stw_fresh", "rudder", "rudder_fresh",
        "drops", "accepted", "commands", "ignored", "warn", "skipped",
        "xte", "xte_fresh", "btk", "bwp", "dwp", "bnx", "bnx_ok", "arrival", "nav_fresh",
    )

    def __init__(self) -> None:
        self.heading = 0
        self.heading_fresh = 0
        self.rot = 0
        self.rot_fresh = 0
        self.stw = 0
        self.stw_fresh = 0
        self.rudder = 0
        self.rudder_fresh = 0
        # the chart plotter's track (NAV mode, issue 19): 129283 / 129284 (+ 129285), or APB / XTE / RMB
        self.xte = 0  # 0.01 m, positive = right of the track
        self.xte_fresh = 0
        self.btk = 0  # 0.0001 rad true: the track (origin -> destination)
        self.bwp = 0  # 0.0001 rad true: position -> destination
        self.dwp = 0  # 0.01 m to the destination
        self.bnx = 0  # 0.0001 rad true: the next leg (when the route is known)
        self.bnx_ok = 0
        self.arrival = 0  # NAV_ARRIVAL 1 | NAV_PERPENDICULAR 2
        self.nav_fresh = 0
        self.drops: Counter[str] = Counter()
        self.accepted: Counter[str] = Counter()
        self.commands: deque[tuple[int, int]] = deque()
        self.ignored: Counter[str] = Counter()
        self.skipped: Counter[str] = Counter()  # well-formed sentences this node does not use
        self.warn = RateLimitedLog(log)

    # ---- samples ---------------------------------------------------------------------------------------
    def drop(self, key: str, detail: str = "") -> None:
        self.drops[key] += 1
        self.warn(key, "dropped %s", detail)

    def offer_heading(self, raw: int | None, reason: str = "range") -> None:
        if type(raw) is int and 0 <= raw <= wire.HEADING_MAX:
            self.heading = raw
            self.heading_fresh = 1
            self.accepted["heading"] += 1
        else:
            self.drop("heading." + reason, repr(raw))

    def offer_rot(self, raw: int | None, reason: str = "range") -> None:
        if type(raw) is int and -wire.ROT_MAX <= raw <= wire.ROT_MAX:
            self.rot = raw
            self.rot_fresh = 1
            self.accepted["rot"] += 1
        else:
            self.drop("rot." + reason, repr(raw))

    def offer_stw(self, raw: int | None, reason: str = "range") -> None:
        if type(raw) is int and 0 <= raw <= wire.STW_MAX:
            self.stw = raw
            self.stw_fresh = 1
            self.accepted["stw"] += 1
        else:
            self.drop("stw." + reason, repr(raw))

    def offer_rudder(self, raw: int | None, reason: str = "range") -> None:
        if type(raw) is int and -wire.RUDDER_MAX <= raw <= wire.RUDDER_MAX:
            self.rudder = raw
            self.rudder_fresh = 1
            self.accepted["rudder"] += 1
        else:
            self.drop("rudder." + reason, repr(raw))

    def offer_xte(self, raw: int | None, reason: str = "range") -> None:
        """A cross-track error, 0.01 m (positive: the ship right of the track)."""
        if type(raw) is int and -wire.XTE_MAX <= raw <= wire.XTE_MAX:
            self.xte = raw
            self.xte_fresh = 1
            self.accepted["xte"] += 1
        else:
            self.drop("xte." + reason, repr(raw))

    def offer_nav(self, btk: int | None, bwp: int | None, dwp: int | None, bnx: int | None = None,
                  arrival: int = 0, reason: str = "range") -> None:
        """Navigation data: the track's bearing, bearing and distance to the destination (each required,
        in range), the next leg's bearing (None: not known), the arrival bits."""
        ok = all(type(v) is int and 0 <= v <= wire.HEADING_MAX for v in (btk, bwp))
        ok = ok and type(dwp) is int and 0 <= dwp <= wire.DIST_MAX
        if not ok or not (bnx is None or (type(bnx) is int and 0 <= bnx <= wire.HEADING_MAX)):
            self.drop("nav." + reason, repr((btk, bwp, dwp, bnx)))
            return
        assert btk is not None and bwp is not None and dwp is not None
        self.btk, self.bwp, self.dwp = btk, bwp, dwp
        self.bnx, self.bnx_ok = (0, 0) if bnx is None else (bnx, 1)
        self.arrival = arrival & 3
        self.nav_fresh = 1
        self.accepted["nav"] += 1

    # ---- commands --------------------------------------------------------------------------------------
    def offer_command(self, cmd: int, arg: int = 0) -> None:
        if len(self.commands) >= CMD_QUEUE_LEN:
            self.drop("command.overflow", f"{cmd}")
            return
        self.commands.append((cmd, arg))
        self.accepted["command"] += 1

    def ignore_command(self, key: str, detail: str) -> None:
        """A command from a source that is not configured: ignored, counted, logged."""
        self.ignored[key] += 1
        self.warn("ignored." + key, "command ignored: %s", detail)

    # ---- to the core -----------------------------------------------------------------------------------
    def fill(self, inp: Any, cmd_none: int = 0) -> None:
        """Copy the latched samples into the core's Inputs record; lower the fresh flags."""
        inp.heading = self.heading
        inp.heading_fresh = self.heading_fresh
        inp.rot = self.rot
        inp.rot_fresh = self.rot_fresh
        inp.stw = self.stw
        inp.stw_fresh = self.stw_fresh
        inp.rudder = self.rudder
        inp.rudder_fresh = self.rudder_fresh
        inp.xte = self.xte
        inp.xte_fresh = self.xte_fresh
        inp.btk, inp.bwp, inp.dwp = self.btk, self.bwp, self.dwp
        inp.bnx, inp.bnx_ok, inp.arrival = self.bnx, self.bnx_ok, self.arrival
        inp.nav_fresh = self.nav_fresh
        self.xte_fresh = self.nav_fresh = 0
        if self.commands:
            inp.cmd, inp.cmd_arg = self.commands.popleft()
        else:
            inp.cmd = cmd_none
            inp.cmd_arg = 0
        self.heading_fresh = self.rot_fresh = self.stw_fresh = self.rudder_fresh = 0

    def counters(self) -> dict[str, Any]:
        return {
            "accepted": dict(self.accepted),
            "dropped": dict(self.drops),
            "dropped_total": sum(self.drops.values()),
            "ignored_commands": dict(self.ignored),
            "unused_sentences": dict(self.skipped),
        }
