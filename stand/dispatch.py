"""The event dispatcher of a stand run: a scenario's timeline (the event language of `events/`,
docs/events.md) played through the Stand API at the first control period whose sim time is the event's
or later.

Operator actions go to the officer of the watch (`stand.watch.WatchOfficer`), who presses the bridge panel's
buttons one per control period; engine orders to his telegraph; waypoints to his navigator; faults to
`stand.inject` / `stand.clear` (a fault with `duration_s` is cleared after it; a spike with `period_s`
repeats until `duration_s` is over), a node restart to `stand.restart`.
"""

from __future__ import annotations

import collections
import dataclasses
import heapq
import math
from collections.abc import Iterable, Mapping
from typing import Any

from events.vocabulary import spike_si
from stand import route as R
from stand.scenario import Event, ScenarioError
from stand.watch import StandAPI, WatchOfficer

RAD = math.pi / 180.0


def fault_call(fault: str, params: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """Scenario fault -> (kind, keyword arguments) of `stand.inject` (stand/rig.py):
    sensors `inject("gyro", mode="dropout")`, the bus `inject("bus", loss=0.2)`, the gear
    `inject("gear", mode="stuck")`. A spike's magnitude is in the event language's units
    (`events.vocabulary.SPIKE_UNITS`: deg for gyro and rudder, m/s for the log, m northwards for the GNSS);
    `count` readings per injection (default one)."""
    if fault in ("dropout", "freeze", "spike", "nan"):
        sensor = str(params["sensor"])
        p: dict[str, Any] = {"mode": fault}
        if fault == "spike":
            p["magnitude"] = spike_si(sensor, params["magnitude"])
            if "count" in params:
                p["count"] = int(params["count"])
        return sensor, p
    if fault == "loss":
        return "bus", {"loss": float(params["percent"]) / 100.0}
    if fault == "delay":
        return "bus", {"delay": float(params["delay_ms"]) / 1000.0}
    if fault in ("duplicate", "reorder"):
        return "bus", {fault: float(params.get("percent", 10.0)) / 100.0}
    if fault == "gear_failure":
        p = {"mode": params.get("mode", "stuck")}
        if "value" in params:  # slow: a rate factor; offset: deg (the gear's sensor offset is in rad)
            p["value"] = float(params["value"]) * (RAD if p["mode"] == "offset" else 1.0)
        return "gear", p
    if fault == "node_restart":
        return "node_restart", {"node": params.get("node", "autopilot")}
    raise ScenarioError(f"unknown fault {fault!r}")


def clear_kind(params: Mapping[str, Any]) -> str:
    """What a `clear` event clears, as `stand.clear(kind)` names it: a sensor, the bus or the gear."""
    if "sensor" in params:
        return str(params["sensor"])
    return "gear" if params.get("fault") == "gear_failure" else "bus"


class EventDispatcher:
    """Plays the timeline: `due(t)` applies every event due at sim time t, then the automatic clears."""

    def __init__(self, stand: StandAPI, officer: WatchOfficer, events: Iterable[Event], source: str) -> None:
        self.stand = stand
        self.officer = officer
        self.source = source
        self.events: collections.deque[Event] = collections.deque(events)
        self.clears: list[tuple[float, int, str, dict[str, Any]]] = []  # a heap: (t, order, kind, kw)

    def due(self, t: float) -> None:
        events = self.events
        while events and events[0].t <= t + 1e-9:
            self.apply(events.popleft())
        clears = self.clears
        while clears and clears[0][0] <= t + 1e-9:
            _, _, kind, _ = heapq.heappop(clears)
            self.stand.clear(kind)
            self.officer.note(f"clear {kind}")

    def apply(self, e: Event) -> None:
        p, a = e.params, e.action
        officer, note = self.officer, self.officer.note
        if a == "heading":
            way = p.get("dir", "short")
            if way == "short":
                officer.order("set_heading", float(p["heading_deg"]),
                              f"preset heading {p['heading_deg']:g} deg")
            else:
                officer.order("set_heading_dir", (float(p["heading_deg"]), way),
                              f"preset heading {p['heading_deg']:g} deg to {way}")
        elif a == "radius":
            officer.order("set_radius", float(p["radius_m"]), f"radius of turn {p['radius_m']:g} m")
        elif a == "xte_limit":
            officer.order("set_xte_limit", float(p["xte_limit_m"]),
                          f"cross-track error limit {p['xte_limit_m']:g} m")
        elif a == "lookahead":
            la = float(p["lookahead_m"])
            if 0.0 < la < 10.0:
                raise ScenarioError(
                    f"{self.source}:{e.line}: lookahead_m {la:g}: 0 (automatic) or 10..10000 m")
            officer.order("set_lookahead", la, f"lookahead {la:g} m" if la else "lookahead automatic")
        elif a == "turn_rate":
            officer.order("set_rate_of_turn", float(p["rate_deg_min"]),
                          f"rate of turn {p['rate_deg_min']:g} deg/min")
        elif a == "heading_change":
            officer.order("change_heading", float(p["delta_deg"]), f"change heading {p['delta_deg']:+g} deg")
        elif a == "speed":
            officer.set_speed(float(p["speed_m_s"]))
            note(f"speed order {officer.speed_order:.2f} m/s")
        elif a == "stw":
            officer.set_stw(float(p["speed_m_s"]))
            note(f"speed-through-water order {officer.speed_order:.2f} m/s (speed governor)")
        elif a == "rpm":
            self.stand.set_rpm_order(float(p["rpm"]))
            note(f"rpm order {p['rpm']:g}")
        elif a == "waypoint":
            nav = officer.nav
            if nav is None:
                raise ScenarioError(
                    f"{self.source}:{e.line}: a waypoint event needs a route or a start position"
                )
            nav.append(
                R.Waypoint(str(p.get("name", f"WP{len(nav.waypoints)}")), float(p["lat"]), float(p["lon"]))
            )
            note(f"waypoint {p.get('name', '')} {p['lat']:.4f}, {p['lon']:.4f}")
        elif a == "engage":
            officer.order("engage", None, "engage (AUTO)")
            if "heading_deg" in p:
                h = float(p["heading_deg"])
                officer.order("set_heading", h, f"preset heading {p['heading_deg']:g} deg")
        elif a == "standby":
            officer.order("standby", None, "standby")
        elif a == "rudder_limit":
            officer.order("set_rudder_limit", float(p["limit_deg"]), f"rudder limit {p['limit_deg']:g} deg")
        elif a == "ack":
            officer.order("ack", None, "acknowledge alarms")
        elif a == "trial":
            amp = float(p.get("amplitude_deg", 0.0))
            levels = int(p.get("levels", 1))
            text = f"sea trial (amplitude {amp:g} deg)" if amp else "sea trial"
            if levels == 2:
                text += ", two-level PRBS"
            officer.order("trial", (amp, levels) if levels == 2 else amp, text)
        elif a == "fault":
            self._fault(e)
        elif a == "clear":
            kind = clear_kind(p)
            self.stand.clear(kind)
            note(f"clear {kind}")

    def _fault(self, e: Event) -> None:
        p = e.params
        kind, kw = fault_call(p["fault"], p)
        if kind == "node_restart":
            self.stand.restart(**kw)
            self.officer.note(f"fault node_restart {kw}")
            return
        self.stand.inject(kind, **kw)
        self.officer.note(f"fault {p['fault']}: inject({kind!r}, {kw})")
        if p["fault"] == "spike" and p.get("period_s"):
            end = e.t + float(p.get("duration_s") or 0.0)
            nxt = e.t + float(p["period_s"])
            if nxt < end:
                self.events.appendleft(dataclasses.replace(e, t=nxt, params={**p, "duration_s": end - nxt}))
                items = sorted(self.events, key=lambda ev: ev.t)
                self.events.clear()
                self.events.extend(items)
            return
        if p.get("duration_s") is not None and p["fault"] != "spike":
            heapq.heappush(self.clears, (e.t + float(p["duration_s"]), len(self.clears), kind, kw))
