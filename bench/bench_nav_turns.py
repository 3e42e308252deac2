"""Where a NAV turn's overshoot of the new track comes from (issue 19): the six turns of
tests/firmware/test_core_nav.py, each broken down into its phases.

The container ship (plant_emulator, ``mss`` gear at 10 deg, weather auto) in sea state 4 with 0.5 kn across
the first leg, radius 2000 m, a leg of 4 km, the turn, 5 km (tests/firmware/navsim.py: the tests' plotter,
1 Hz, arrival circle 185 m, the perpendicular through the waypoint). Per turn: where the core took the
wheel-over point (the distance before the waypoint along the old leg) beside the arc's tangent point
R tan(a/2) (the difference is the lead the core used); the ship's distance from the new leg when the
reference's turn ended (``ntr`` left NTR_TURN; + = short of the new track, on the turn's inside; - =
beyond it); the overshoot of the new track (the test's figure: the largest distance beyond it while the
plotter is on the new leg); the radius fitted over 30-70 % of the heading change; whether the plotter
sequenced to the new leg at all. The overshoot counts while NAV steers (the route's end is heading mode).

    .venv/bin/python bench/bench_nav_turns.py [--only 0,3] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "firmware"))
import navsim  # noqa: E402  (the tests' plotter and closed loop)

from firmware.core import io  # noqa: E402

TURNS = ((5.0, 90.0), (7.0, 90.0), (8.4, -60.0), (5.0, -60.0), (8.4, 90.0), (7.0, -60.0))  # test_core_nav
RADIUS = 2000
LEG_IN = 4000.0


def figures(speed: float, change: float) -> dict[str, object]:
    a = math.radians(change)
    route = [(0.0, 0.0), (LEG_IN, 0.0), (LEG_IN + 5000.0 * math.cos(a), 5000.0 * math.sin(a))]
    r = navsim.run(route, speed=speed, seconds=9000.0 / speed * 1.1, radius=RADIUS)
    n, e = np.array(r.north), np.array(r.east)
    x, leg, ntr = np.array(r.xte), np.array(r.leg), np.array(r.ntr)
    sgn = 1.0 if change > 0 else -1.0
    wp = route[1]
    bt = math.atan2(route[2][1] - wp[1], route[2][0] - wp[0])
    # the distance from the new leg, + on the turn's inside (short of it)
    inside = sgn * (-(n - wp[0]) * math.sin(bt) + (e - wp[1]) * math.cos(bt))
    turning = np.flatnonzero(ntr == 1)
    sequenced = bool((leg == 1).any())
    out: dict[str, object] = {"speed": speed, "change": change, "sequenced": sequenced}
    if turning.size:
        iw, ie = int(turning[0]), int(turning[-1]) + 1
        tangent = RADIUS * math.tan(abs(a) / 2.0)
        out["wheel_over_m"] = round(LEG_IN - float(n[iw]), 1)
        out["tangent_m"] = round(tangent, 1)
        out["lead_m"] = round(LEG_IN - float(n[iw]) - tangent, 1)
        out["turn_end_from_new_leg_m"] = round(float(inside[min(ie, len(inside) - 1)]), 1)
    nav = np.array(r.mode) == io.MODE_NAV  # not the drift after the end of the track (heading mode)
    out["overshoot_m"] = round(max(0.0, float(np.max(-sgn * x[(leg == 1) & nav]))), 1) if sequenced else None
    h = sgn * np.degrees(np.unwrap(np.array(r.heading)))
    h = h - h[0]
    mid = (h > 0.3 * abs(change)) & (h < 0.7 * abs(change))
    out["radius_m"] = round(navsim.fit_radius(list(n[mid]), list(e[mid])), 1)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="", help="comma-separated indices of the turns (0-5), default all")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        idx = [int(i) for i in args.only.split(",") if i.strip()] or list(range(len(TURNS)))
        if any(not 0 <= i < len(TURNS) for i in idx):
            raise ValueError
    except ValueError:
        print(f"bench_nav_turns: error: --only takes indices 0-{len(TURNS) - 1}, got {args.only!r}",
              file=sys.stderr)
        return 2
    rows = []
    for i in idx:
        print(f"bench_nav_turns: {TURNS[i][0]} m/s {TURNS[i][1]:+.0f} deg", file=sys.stderr, flush=True)
        rows.append(figures(*TURNS[i]))
    if args.json:
        print(json.dumps({"radius": RADIUS, "turns": rows}))
        return 0
    print(f"radius {RADIUS} m, sea state 4, 0.5 kn across the first leg")
    print("| speed m/s | turn | wheel-over before WP m | tangent R tan(a/2) m | lead m "
          "| from the new leg at the turn's end m (+ short) | overshoot m | radius m |")
    print("|---|---|---|---|---|---|---|---|")
    for rw in rows:
        ov = rw["overshoot_m"] if rw["sequenced"] else "never sequenced"
        print(f"| {rw['speed']} | {rw['change']:+.0f} | {rw.get('wheel_over_m', '-')} "
              f"| {rw.get('tangent_m', '-')} | {rw.get('lead_m', '-')} "
              f"| {rw.get('turn_end_from_new_leg_m', '-')} | {ov} | {rw['radius_m']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
