"""The officer of the watch of a stand run: the bridge panel's buttons, the engine telegraph, the navigator.

The officer presses the panel's buttons one per control period (a panel sends one command at a time; the core
takes one command per tick): the scenario's orders (queued by `stand.dispatch.EventDispatcher`) and his own.
With a route he looks at the position every `NAV_EVERY_S` of sim time and turns the preset-heading knob on
arrival at each waypoint (`stand.route.Navigator`); he re-sends a preset heading that did not take. An engage
that the autopilot refuses (no valid heading yet) is pressed again after `ENGAGE_RETRY_S`, at most
`ENGAGE_TRIES` times; each press is in the run's event list.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from stand import metrics as M
from stand import route as R

RAD = math.pi / 180.0
NAV_EVERY_S = 5.0  # the navigator looks at the position every 5 s of sim time
# The ship has steadied on the heading to steer when it has stayed within STEADY_DEG of it for STEADY_S (as
# the officer sees it on the display); the navigator's re-aims wait for it, at most STEADY_MAX_S after an
# order (a ship that cannot keep within the band in heavy weather is still brought back to its waypoint).
STEADY_DEG = 1.0
STEADY_S = 60.0
STEADY_MAX_S = 900.0
ENGAGE_RETRY_S = 2.0
ENGAGE_TRIES = 3


class Panel(Protocol):
    """The bridge panel's buttons (`bus.devices.panel.BridgePanel`): what the officer presses; `notes`, what
    the panel's follow-up did (the run loop moves them to the timeline), and its `counters()` (`resent`,
    `unconfirmed`, ...)."""

    notes: list[str]

    def counters(self) -> Mapping[str, int]: ...
    def engage(self) -> Any: ...
    def standby(self) -> Any: ...
    def track(self) -> Any: ...
    def set_heading(self, rad: float, direction: str | None = None) -> Any: ...
    def set_radius(self, m: float) -> Any: ...
    def set_rate_of_turn(self, rad_s: float) -> Any: ...
    def set_xte_limit(self, m: float) -> Any: ...
    def set_lookahead(self, m: float) -> Any: ...
    def change_heading(self, rad: float) -> Any: ...
    def set_rudder_limit(self, rad: float) -> Any: ...
    def ack(self) -> Any: ...
    def trial(self, amplitude: float = 0.0, levels: int = 1) -> Any: ...


class StandAPI(Protocol):
    """What a run drives (`stand.rig.Stand`, docs/architecture.md "The stand rig"; the tests' double
    `tests/stand/stand_fakes.FakeStand`)."""

    panel: Panel
    core_build: str  # which build of the autopilot's core steps: c | python | twin (metrics.json core_build)
    core_notice: str | None  # why the default core fell back to the Python one (None: it did not)

    @property
    def sim_time(self) -> float: ...
    def tick(self) -> None: ...
    def snapshot(self) -> dict[str, Any]: ...
    def set_speed_order(self, m_s: float) -> None: ...
    def set_stw_order(self, m_s: float) -> None: ...
    def set_rpm_order(self, rpm: float) -> None: ...
    def inject(self, kind: str, **params: Any) -> None: ...
    def clear(self, kind: str) -> None: ...
    def restart(self, node: str = "autopilot") -> None: ...
    def counters(self) -> Mapping[str, Any]: ...
    def close(self) -> Any: ...


class WatchOfficer:
    """Presses the panel's buttons, works the engine telegraph and follows the navigator."""

    def __init__(
        self,
        stand: StandAPI,
        note: Callable[[str], None],
        nav: R.Navigator | None = None,
        *,
        u_nom: float = 7.0,
        speed_order: float | None = None,
        start: Mapping[str, float] | None = None,
        stop_on_arrival: bool = True,
        record_order: Callable[[float, str, float], None] | None = None,
    ) -> None:
        self.stand = stand
        self.note = note
        # each heading order as sent: (t, "heading" | "change", deg), for the metrics (Recorder.order)
        self.record_order = record_order
        self.nav = nav
        self.u_nom = u_nom
        self.speed_order = speed_order  # the engine telegraph's last order (m/s), as recorded
        self.start = dict(start or {})  # the position before the first snapshot has one
        self.stop_on_arrival = stop_on_arrival
        self.last: dict[str, Any] = {}  # the display: the last snapshot
        self.actions: collections.deque[tuple[str, Any, str]] = collections.deque()  # one per tick
        self.leg = 0
        self.leg_courses: dict[int, float] = {}  # each leg's first heading order, deg
        # False in track mode with NAV (stand/track.py): the plotter's track steers, the navigator keeps the
        # legs and the speed profile and orders no headings
        self.headings = True
        self._nav_next = 0.0
        self._steady_since: float | None = None  # since when the ship has kept within STEADY_DEG
        self._ordered_at = -math.inf  # the last heading order the officer gave
        self._engage_wanted = False
        self._engage_since = 0.0
        self._engage_tries = 0

    # ---- orders -----------------------------------------------------------------------------------------
    def order(self, name: str, arg: Any, text: str) -> None:
        """Queue a panel action (`engage`, `standby`, `set_heading` deg, `set_heading_dir` (deg, "port" |
        "starboard"), `change_heading` deg, `set_rudder_limit` deg, `set_radius` m, `set_rate_of_turn`
        deg/min, `set_xte_limit` m, `set_lookahead` m, `ack`, `trial` deg); `text` goes to the run's event
        list when it is sent."""
        self.actions.append((name, arg, text))

    def set_speed(self, m_s: float) -> None:
        """The engine telegraph (not on the bus)."""
        self.speed_order = m_s
        self.stand.set_speed_order(m_s)

    def set_stw(self, m_s: float) -> None:
        """A speed-through-water order (the engine's speed governor), recorded as the speed order."""
        self.speed_order = m_s
        self.stand.set_stw_order(m_s)

    def press_next(self) -> None:
        """Send the next queued panel action, if any (one per control period)."""
        if not self.actions:
            return
        name, arg, text = self.actions.popleft()
        panel = self.stand.panel
        if name == "engage":
            panel.engage()
            self._engage_wanted = True
            self._engage_since = self.stand.sim_time
            self._engage_tries += 1
        elif name == "track":
            panel.track()
        elif name == "standby":
            panel.standby()
            self._engage_wanted = False
        elif name == "set_heading":
            panel.set_heading((arg % 360.0) * RAD)
            self._ordered_at = self.stand.sim_time
            self._steady_since = None
            if self.record_order is not None:
                self.record_order(self.stand.sim_time, "heading", arg % 360.0)
        elif name == "set_heading_dir":
            deg, way = arg
            panel.set_heading((deg % 360.0) * RAD, way)
            if self.record_order is not None:
                self.record_order(self.stand.sim_time, "heading_" + way, deg % 360.0)
        elif name == "set_radius":
            panel.set_radius(arg)
            if self.record_order is not None:
                self.record_order(self.stand.sim_time, "radius", arg)
        elif name == "set_xte_limit":
            panel.set_xte_limit(arg)
        elif name == "set_lookahead":
            panel.set_lookahead(arg)
        elif name == "set_rate_of_turn":
            panel.set_rate_of_turn(arg / 60.0 * RAD)
        elif name == "change_heading":
            panel.change_heading(arg * RAD)
            if self.record_order is not None:
                self.record_order(self.stand.sim_time, "change", arg)
        elif name == "set_rudder_limit":
            panel.set_rudder_limit(arg * RAD)
        elif name == "ack":
            panel.ack()
        elif name == "trial":
            amp, levels = arg if isinstance(arg, tuple) else (arg, 1)
            panel.trial(float(amp or 0.0) * RAD, int(levels))
        self.note(text)

    # ---- the watch --------------------------------------------------------------------------------------
    def navigate(self, t: float) -> None:
        """Every NAV_EVERY_S: the position to the navigator; its heading and speed orders; a preset heading
        that did not take is sent again."""
        nav = self.nav
        if nav is None or t + 1e-9 < self._nav_next:
            return
        self._nav_next = t + NAV_EVERY_S
        last = self.last
        la, lo = last.get("lat", self.start.get("lat")), last.get("lon", self.start.get("lon"))
        if la is None or lo is None or la != la or lo != lo:
            return
        order = nav.update(t, float(la), float(lo), steady=self.steady(t))
        self.leg = nav.record_leg  # the leg a sample belongs to (until abeam of a port, the one ending there)
        if order is not None:
            if order.heading_deg is not None and self.headings:
                self.leg_courses.setdefault(nav.leg, order.heading_deg)
                self.order("set_heading", order.heading_deg,
                           f"navigator: {order.note}, heading {order.heading_deg:.1f} deg")
            if order.speed_m_s is not None and not (nav.done and not self.stop_on_arrival):
                self.set_speed(order.speed_m_s)
                self.note(f"navigator: speed order {order.speed_m_s:.2f} m/s "
                          f"({order.speed_m_s / self.u_nom:.2f} U_nom)")
        # the officer of the watch checks the display: re-send a preset heading that did not take
        hts = last.get("heading_to_steer")
        h_nav = nav.heading
        if (
            self.headings
            and h_nav is not None
            and not self.actions
            and M.engaged(last.get("mode"))
            and hts is not None
            and abs(M.wrap180(float(hts) / RAD - h_nav)) > 0.2
        ):
            self.order("set_heading", h_nav, f"navigator: heading {h_nav:.1f} deg (again)")

    def steady(self, t: float) -> bool:
        """The ship has steadied on the heading to steer: within STEADY_DEG of it for STEADY_S since the last
        heading order (or that order is STEADY_MAX_S old). Called every NAV_EVERY_S with the display."""
        last = self.last
        hts, hd = last.get("heading_to_steer"), last.get("heading")
        near = (
            hts is not None and hd is not None and hd == hd and hts == hts
            and abs(M.wrap180((float(hd) - float(hts)) / RAD)) <= STEADY_DEG
        )
        if not near:
            self._steady_since = None
        elif self._steady_since is None:
            self._steady_since = t
        return (self._steady_since is not None and t - self._steady_since >= STEADY_S) or (
            t - self._ordered_at >= STEADY_MAX_S
        )

    def arrived(self) -> bool:
        """The route is done and the run stops on arrival."""
        return self.nav is not None and self.nav.done and self.stop_on_arrival

    def check_engage(self, t: float) -> None:
        """An engage that did not take is pressed again after ENGAGE_RETRY_S, at most ENGAGE_TRIES times."""
        engaged = M.engaged(self.last.get("mode"))
        if self._engage_wanted and not engaged and t - self._engage_since >= ENGAGE_RETRY_S:
            if self._engage_tries < ENGAGE_TRIES:
                self.actions.appendleft(("engage", None, "engage again (not engaged after 2 s)"))
            else:
                self._engage_wanted = False
                self.note("engage refused 3 times: left in standby")
        elif self._engage_wanted and engaged:
            self._engage_wanted = False
            self._engage_tries = 0

    def progress(self) -> str:
        nav = self.nav
        if nav is None or nav.done:
            return ""
        return f"leg {nav.leg + 1}/{len(nav.leg_lengths_m)} to {nav.legs[-1].end}"

    def legs(self) -> list[dict[str, Any]] | None:
        """The route's legs as sailed (for the metrics), or None without a route."""
        if self.nav is None:
            return None
        return [
            {"index": lg.index, "from": lg.start, "to": lg.end, "t_start": lg.t_start, "t_end": lg.t_end}
            for lg in self.nav.legs
        ]
