"""Track mode of a stand run (issue 19): the chart plotter in the rig, the officer's part, the track metrics.

`[route] mode = "track"` (`stand crossing --mode track`): the route (the crossing's waypoints, or the
scenario's) becomes the chart plotter's route (`bus.devices.plotter.ChartPlotter` in the rig beside the panel,
`StandConfig.plotter_route`); the officer engages, sets the preset radius (`[route] turn_radius_m`) and, when
the firmware has NAV mode (`firmware.core.io.MODE_NAV`), presses track control on the panel; from then on he
orders no headings (the navigator keeps the legs and the speed profile). A firmware without NAV mode is
steered by the navigator's headings as in heading mode while the plotter measures and sends (the run's
report says so): the plotter's wire can be tested before NAV lands.

`TrackMeter` samples, at each recorded sample, the true position (the plant's) against the plotter's active
leg: the cross-track error and the distance along it, in `track.csv` (t_s, leg, segment, xte_m, along_m);
a heading-mode run writes no such file and its other files stay as they were. Per crossing leg
(`leg_metrics`): `xte_rms_m` / `xte_max_m` over the leg; `xte_straight_rms_m` / `xte_straight_max_m` on the
straight parts (the samples farther than the turn's zone from both ends of their segment: at a turn of the
route the wheel-over distance R tan(a/2) plus `TURN_ZONE_EXTRA_M`, none at its ends); `track_km` (sailed)
beside `route_km` (the route's length between the points abeam the leg's first and last samples: a leg that
ends on an arrival circle is not charged the circle) and their difference (`track_length_error_pct`, goal
within 1 %), and the same against the route with its turns as the arcs of the set radius (`route_arcs_km`,
`track_vs_arcs_pct`: each waypoint passed cut by 2 R tan(a/2) - R a, the length a track on the radius sails;
the polyline charges a turning ship for the corner it was told to cut); per turn (`turns`: a change of the
route's course of at least `TURN_MIN_DEG`) the radius sailed (a least-squares circle through the positions
while the heading is 30-70 % of the way round, as `stand.metrics.radius_turns`) beside the set one and its
error, and the overshoot of the new track (once the cross-track error has changed sign from the side the ship
joined the new leg on, the largest beyond it, over the new leg's first stretch: the turn's zone and three
turning radii, up to the next turn's zone).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bus.devices.plotter import ARRIVAL_M, ChartPlotter, RoutePoint, inverse, track_fix
from stand import route as R

TURN_MIN_DEG = 20.0
TURN_ZONE_EXTRA_M = 500.0
TRACK_FILE = "track.csv"
ARC_MARGIN_M = 100.0  #: m beyond the arc's nearest approach to its waypoint: a turn's smallest circle
ARRIVAL_MIN_M = 50.0  #: m: a plotter's smallest arrival circle


def has_nav() -> bool:
    """Whether the firmware core has NAV mode (issue 19, the firmware half)."""
    from firmware.core import io

    return hasattr(io, "MODE_NAV")


def plotter_route(wps: Sequence[R.Waypoint], nav: R.Navigator | None = None,
                  radius_m: float | None = None) -> list[RoutePoint]:
    """The stand's route as the plotter's: each waypoint's name and position, and its arrival circle that of
    the run's navigator (`Navigator.arrival_m`: the scenario's arrival radius or, on a shortened route, the
    wheel-over distance of the turn there), so that the plotter advances where the run's legs turn.

    With the set radius of the turns (`radius_m`, track mode) the circle at a turn is kept within
    `arrival_bounds_m` (issue 19, plotarc): no larger than the arc's start R tan(a/2), so that the ship
    reaches the core's wheel-over point (R tan(a/2) plus its lead) before the plotter advances to the next
    leg, and no smaller than the arc's nearest approach to the waypoint plus `ARC_MARGIN_M`, so that a ship
    on the arc enters it (a turn of 90 deg or more never crosses the perpendicular through the waypoint)."""
    circles = [None if nav is None else nav.arrival_m(i) for i in range(len(wps))]
    if radius_m is not None and len(wps) > 2:
        pts = [RoutePoint(w.name, w.lat, w.lon) for w in wps]
        for i, change in enumerate(course_changes_deg(pts)):
            if 0 < i < len(wps) - 1:
                lo, hi = arrival_bounds_m(change, radius_m)
                c = circles[i]
                circles[i] = min(hi, max(lo, ARRIVAL_M if c is None else c))
    return [RoutePoint(w.name, w.lat, w.lon, circles[i]) for i, w in enumerate(wps)]


def arrival_bounds_m(change_deg: float, radius_m: float) -> tuple[float, float]:
    """The plotter's arrival circle at a turn of `change_deg` on the arc of `radius_m` (m): (lowest, highest).
    The highest is the arc's start, R tan(a/2) from the waypoint (the core's wheel-over point is its lead
    before it); the lowest the arc's nearest approach R (1/cos(a/2) - 1) plus `ARC_MARGIN_M`, or
    `ARRIVAL_MIN_M` (a plotter's smallest circle), but never above the highest (a small turn: the plotter
    then advances at the perpendicular through the waypoint, which the arc crosses mid-turn)."""
    half = math.radians(min(abs(change_deg), 150.0)) / 2.0
    hi = radius_m * math.tan(half)
    lo = max(ARRIVAL_MIN_M, radius_m * (1.0 / math.cos(half) - 1.0) + ARC_MARGIN_M)
    return min(lo, hi), hi


RADIUS_RATE_FRACTION = 0.8  #: a widened radius asks for this fraction of the reference's rate at the limit


def feasible_radius_m(cfg: Any, speed_m_s: float) -> float:
    """The smallest radius the autopilot's NAV turn makes at `speed_m_s` (m): the speed over the rate the
    planned law's reference turns at with the rudder at its limit (`firmware.core.track.rmax_nav`: the
    working point's r_max = 0.4 K limit, K the point's at this speed, on the core's `cfg` with its boot
    rudder limit), at RADIUS_RATE_FRACTION of it (the arc's rate correction needs room above U/R). A set
    radius under it: the reference turns at its cap, not at U/R, the wheel-over point is the set radius's,
    and the ship ends beyond the new track (300 m at 7 m/s: 545 m)."""
    from firmware.core import State, bank, io, track
    from firmware.core.fixed import clamp

    st = State()
    st.stw = max(1, int(round(speed_m_s * 100.0)))
    st.point = bank.indicated_point(cfg, 0, st.stw, 0)
    st.rudder_limit = clamp(cfg.rudder_limit, io.RUDDER_LIMIT_MIN, cfg.rudder_max)
    r = track.rmax_nav(cfg, st)  # Q(RQ) fine per tick
    rate = r / float(1 << (io.RQ + io.FINE_SHIFT)) * 1e-4 / (cfg.ts_ms / 1000.0)  # rad/s
    return math.inf if rate <= 0.0 else speed_m_s / (RADIUS_RATE_FRACTION * rate)


def widen_radius(sc: Any, cfg: Any) -> str | None:
    """Track mode: a set radius (`sc.turn_radius_m`) under what the rudder makes at the run's highest ordered
    speed (`feasible_radius_m`) is widened to that (rounded up to 10 m, in `sc`: the officer's preset, the
    plotter's circles, the metrics' set radius) and said so (the returned note; None: not widened)."""
    speeds = [float(v) for v in [sc.initial.get("speed_m_s")] +
              [e.params.get("speed_m_s") for e in sc.events if e.action == "speed"] if v]
    if not sc.turn_radius_m or not speeds:
        return None
    u = max(speeds)
    need = math.ceil(feasible_radius_m(cfg, u) / 10.0) * 10.0
    if not math.isfinite(need) or need <= sc.turn_radius_m:
        return None
    asked, sc.turn_radius_m = sc.turn_radius_m, need
    return (f"Track: the set radius {asked:g} m is under what the rudder makes at {u:g} m/s (the reference's "
            f"rate at the rudder limit, at {RADIUS_RATE_FRACTION:g} of it): the turns are on {need:g} m.")


def course_changes_deg(route: Sequence[RoutePoint]) -> list[float]:
    """The course change at each waypoint (deg, + starboard): the next leg's initial course against the
    leg's final one; 0 at the first and the last."""
    out = [0.0]
    for a, b, c in zip(route, route[1:], route[2:], strict=False):
        course_in = R.inverse(a.lat, a.lon, b.lat, b.lon)[2]
        course_out = R.inverse(b.lat, b.lon, c.lat, c.lon)[1]
        out.append(R.wrap180(course_out - course_in))
    out.append(0.0)
    return out


def wheel_over_m(change_deg: float, radius_m: float) -> float:
    return radius_m * math.tan(math.radians(min(abs(change_deg), 150.0)) / 2.0)


class TrackMeter:
    """The true position against the plotter's active leg, at each recorded sample."""

    def __init__(self, plotter: ChartPlotter) -> None:
        self.plotter = plotter
        self.route = list(plotter.route)
        self.rows: list[tuple[float, int, int, float, float, float, float, float]] = []

    def sample(self, t: float, lat: float, lon: float, heading: float, leg: int) -> None:
        if lat != lat or lon != lon:
            return
        seg = self.plotter.leg
        a, b = self.route[seg - 1], self.route[seg]
        tf = track_fix(a.lat, a.lon, b.lat, b.lon, lat, lon)
        self.rows.append((round(t, 3), leg, seg, tf.xte, tf.along, lat, lon, heading))

    def write_csv(self, path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(("t_s", "leg", "segment", "xte_m", "along_m"))
            for t, leg, seg, xte, along, *_ in self.rows:
                w.writerow((f"{t:.6g}", leg, seg, f"{xte:.3f}", f"{along:.1f}"))


def _rms(xs: list[float]) -> float | None:
    return math.sqrt(sum(x * x for x in xs) / len(xs)) if xs else None


def _r(v: float | None, nd: int = 2) -> float | None:
    return None if v is None or v != v else round(v, nd)


def leg_metrics(meter: TrackMeter, n_legs: int, radius_m: float | None,
                legs_planned_m: Sequence[float]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(per crossing leg: the xte figures and the track's length against the route's; the turns)."""
    from stand.metrics import fit_circle, unwrap

    route = meter.route
    rows = meter.rows
    changes = course_changes_deg(route)
    seg_len = [0.0] + [inverse(a.lat, a.lon, b.lat, b.lon)[0] for a, b in zip(route, route[1:], strict=False)]
    rad = radius_m or 0.0
    zone = [wheel_over_m(c, rad) + TURN_ZONE_EXTRA_M if abs(c) >= TURN_MIN_DEG else 0.0 for c in changes]
    out: list[dict[str, Any]] = []
    for k in range(n_legs):
        sel = [r for r in rows if r[1] == k]
        xs = [r[3] for r in sel]
        straight = [r[3] for r in sel if r[4] > zone[r[2] - 1] and r[4] < seg_len[r[2]] - zone[r[2]]]
        dist = 0.0
        for p, q in zip(sel, sel[1:], strict=False):
            dist += inverse(p[5], p[6], q[5], q[6])[0]
        covered = None
        if sel:
            (s0, a0), (s1, a1) = (sel[0][2], sel[0][4]), (sel[-1][2], sel[-1][4])
            covered = a1 - a0 if s0 == s1 else (seg_len[s0] - a0) + sum(seg_len[s0 + 1 : s1]) + a1
        arcs = None
        if covered:
            # the route as the plotter's turns make it (the fair length for a track on the radius): each
            # waypoint the leg passes cut by its arc tangent to both segments (2 t - R' a, t = R tan(a/2)
            # at most the shorter segment, R' = t / tan(a/2))
            arcs = covered
            for i in range(s0, s1):
                a_rad = math.radians(min(abs(changes[i]), 179.0))
                if rad <= 0.0 or a_rad < math.radians(TURN_MIN_DEG):
                    continue
                t = min(rad * math.tan(a_rad / 2.0), seg_len[i], seg_len[i + 1])
                arcs -= 2.0 * t - t / math.tan(a_rad / 2.0) * a_rad
        out.append({
            "xte_rms_m": _r(_rms(xs)),
            "xte_max_m": _r(max((abs(x) for x in xs), default=None) if xs else None),
            "xte_straight_rms_m": _r(_rms(straight)),
            "xte_straight_max_m": _r(max((abs(x) for x in straight), default=None) if straight else None),
            "track_km": _r(dist / 1000.0, 3),
            "route_km": _r(covered / 1000.0, 3) if covered else None,
            "track_length_error_pct": _r(100.0 * (dist - covered) / covered if covered else None, 3),
            "route_arcs_km": _r(arcs / 1000.0, 3) if arcs else None,
            "track_vs_arcs_pct": _r(100.0 * (dist - arcs) / arcs if arcs else None, 3),
        })
    turns: list[dict[str, Any]] = []
    hu = unwrap([r[7] for r in rows])
    for i in range(1, len(route) - 1):
        ch = changes[i]
        if abs(ch) < TURN_MIN_DEG:
            continue
        # the turn: the samples of the segment into waypoint i within its zone, and those of the next one
        idx = [j for j, r in enumerate(rows)
               if (r[2] == i and r[4] > seg_len[i] - zone[i]) or (r[2] == i + 1 and r[4] < zone[i])]
        if len(idx) < 3:
            continue
        h0 = hu[idx[0]]
        steady = [j for j in idx if 0.3 <= (hu[j] - h0) / ch <= 0.7]
        ky = 111_120.0
        radius = None
        if len(steady) >= 3:
            lat0 = rows[steady[0]][5]
            kx = ky * math.cos(math.radians(lat0))
            radius = fit_circle([(rows[j][6] - rows[steady[0]][6]) * kx for j in steady],
                                [(rows[j][5] - lat0) * ky for j in steady])
        # the new track's first stretch: the turn's zone and three turning radii (or 3 km) beyond it
        reach = zone[i] + (3.0 * rad if rad else 3000.0)
        if i + 1 < len(route) - 1:  # and before the next turn's zone
            reach = min(reach, seg_len[i + 1] - zone[i + 1])
        new = [r[3] for r in rows if r[2] == i + 1 and r[4] <= reach]
        # the overshoot: once the ship has come onto the new track (its cross-track error changed sign from
        # the side it joined it on), the farthest it went beyond it
        over = 0.0
        if new:
            side = 1.0 if new[0] > 0 else -1.0
            crossed = [j for j, x in enumerate(new) if x * side <= 0]
            if crossed:
                over = max(-x * side for x in new[crossed[0]:])
        turns.append({
            "waypoint": route[i].name, "change_deg": _r(ch, 1), "radius_set_m": radius_m,
            "radius_m": _r(radius, 1), "points": len(steady),
            "radius_error_pct": _r(100.0 * (radius - radius_m) / radius_m) if radius and radius_m else None,
            "overshoot_m": _r(max(0.0, over)),
        })
    return out, turns


def summary(per_leg: list[dict[str, Any]], turns: list[dict[str, Any]]) -> dict[str, Any]:
    """The run's track figures: the worst leg's, the worst turn's."""
    def worst(key: str, rows: list[dict[str, Any]]) -> float | None:
        vals = [abs(r[key]) for r in rows if r.get(key) is not None]
        return max(vals) if vals else None

    return {
        "xte_straight_rms_m": worst("xte_straight_rms_m", per_leg),
        "xte_straight_max_m": worst("xte_straight_max_m", per_leg),
        "xte_max_m": worst("xte_max_m", per_leg),
        "track_length_error_max_pct": worst("track_length_error_pct", per_leg),
        "track_vs_arcs_max_pct": worst("track_vs_arcs_pct", per_leg),
        "turn_radius_error_max_pct": worst("radius_error_pct", turns),
        "turn_overshoot_max_m": worst("overshoot_m", turns),
        "turns": turns,
    }


def plot(meter: TrackMeter, folder: Path) -> list[Path]:
    """plots/xte.png (the cross-track error over time) and plots/track_route.png (the track beside the
    route, in km east and north of the first waypoint)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = meter.rows
    if not rows:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot([r[0] / 3600.0 for r in rows], [r[3] for r in rows], lw=0.8, color="tab:blue")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time (h)")
    ax.set_ylabel("cross-track error (m, + starboard of the track)")
    ax.set_title("Cross-track error to the plotter's active leg")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    p = folder / "xte.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    out.append(p)
    lat0, lon0 = meter.route[0].lat, meter.route[0].lon
    ky = 111.12
    kx = ky * math.cos(math.radians(lat0))
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot([(w.lon - lon0) * kx for w in meter.route], [(w.lat - lat0) * ky for w in meter.route],
            "o--", color="tab:gray", lw=1.0, ms=4, label="route (plotter)")
    ax.plot([(r[6] - lon0) * kx for r in rows], [(r[5] - lat0) * ky for r in rows], color="tab:blue",
            lw=1.0, label="track sailed")
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    ax.set_title("The track beside the route")
    fig.tight_layout()
    p = folder / "track_route.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    out.append(p)
    return out


NAV_CONFIRM_S = 10.0  #: track control not shown by the status within this long: back to heading mode
_MODE_NAV = 5  #: the 65300 mode NAV (firmware.core.io MODE_NAV; bus/devices/panel.py `_NAV`)


def watch(officer: Any, sc: Any, state: dict[str, Any]) -> None:
    """The officer's track-mode round (once per control period, before his press): the preset radius once,
    then, with NAV in the firmware and the autopilot engaged, track control once. Not shown by the
    autopilot's status within NAV_CONFIRM_S (a firmware whose core has NAV and whose HAL does not take the
    command yet), he goes back to ordering the navigator's headings and says so."""
    from stand import metrics as M

    if not state.get("radius") and sc.turn_radius_m:
        state["radius"] = True
        wide = f" (widened from {state['asked']:g} m)" if state.get("asked") else ""
        officer.order("set_radius", float(sc.turn_radius_m),
                      f"track: preset radius {sc.turn_radius_m:g} m{wide}")
    if not state.get("nav"):
        return
    mode = officer.last.get("mode")
    if not state.get("pressed"):
        if M.engaged(mode) and not officer.actions:
            state["pressed"] = True
            state["pressed_t"] = officer.stand.sim_time
            officer.order("track", None, "track control: the autopilot follows the plotter's track")
        return
    if mode == _MODE_NAV:
        state["engaged"] = True
    elif not state.get("engaged") and not state.get("gave_up") \
            and officer.stand.sim_time - state["pressed_t"] >= NAV_CONFIRM_S:
        state["gave_up"] = True
        officer.headings = True
        officer.note(f"track control not shown by the autopilot after {NAV_CONFIRM_S:g} s: the navigator's "
                     "headings steer (heading mode)")


__all__ = ["TRACK_FILE", "TrackMeter", "arrival_bounds_m", "feasible_radius_m", "has_nav", "leg_metrics",
           "plot", "plotter_route", "summary", "watch", "widen_radius"]
