"""Track keeping side by side (issue 19): NAV mode against the heading mode the crossing uses today.

The container ship (plant_emulator, ``mss`` gear, rudder limit 10 deg, weather auto) in sea state 4 with a
0.5 kn current across the first leg, steered over one route by the fixed-point core in two ways in one run
of this script: ``heading``, the crossing's navigator (stand/route.py: the bearing to the next waypoint every
5 s, re-aimed when it drifts 1 deg, the next waypoint from the wheel-over distance R tan(change / 2), radius
turns), and ``nav`` (NAV mode: the plotter's cross-track error and bearings, firmware/core/track.py).
Prints per mode and leg the cross-track error from the nearest leg on its straight part (between the
planned turns' tangent points, R tan(change / 2) from each waypoint): RMS and max; and after each turn the
largest error beyond the new track on the turn's outside (overshoot). The plotter is the tests'
(``tests/firmware/navsim.py``: flat earth, 1 Hz, arrival circle 185 m).

    .venv/bin/python bench/bench_nav.py [--speed 7.0] [--radius 2000] [--json]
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

ROUTE_LEGS = ((0.0, 5000.0), (90.0, 5000.0), (30.0, 5000.0), (-60.0, 5000.0))  # (turn deg, length m)


def route() -> list[tuple[float, float]]:
    pts = [(0.0, 0.0)]
    b = 0.0
    for turn, length in ROUTE_LEGS:
        b += math.radians(turn)
        n, e = pts[-1]
        pts.append((n + length * math.cos(b), e + length * math.sin(b)))
    return pts


def nearest_leg(pts: list[tuple[float, float]], n: float, e: float) -> tuple[int, float, float]:
    """The leg nearest to the position, the along-track position on it and the signed distance from it
    (right positive): the track the ship keeps whatever leg the plotter still reports."""
    best = (0, 0.0, math.inf)
    for i in range(len(pts) - 1):
        (an, ae), (bn, be) = pts[i], pts[i + 1]
        ln = math.hypot(bn - an, be - ae)
        un, ue = (bn - an) / ln, (be - ae) / ln
        s = (n - an) * un + (e - ae) * ue
        xte = -(n - an) * ue + (e - ae) * un
        cn, ce = an + min(max(s, 0.0), ln) * un, ae + min(max(s, 0.0), ln) * ue
        d = math.hypot(n - cn, e - ce)
        if d < abs(best[2]) - 1e-9:
            best = (i, s, xte if 0.0 <= s <= ln else math.copysign(d, xte))
    return best


def figures(mode: str, speed: float, radius: int) -> dict[str, object]:
    pts = route()
    seconds = sum(length for _, length in ROUTE_LEGS) / speed * 1.1
    r = navsim.run(pts, speed=speed, seconds=seconds, radius=radius, mode=mode)
    near = [nearest_leg(pts, n, e) for n, e in zip(r.north, r.east, strict=True)]
    leg = np.array([i for i, _, _ in near])
    along = np.array([s for _, s, _ in near])
    x = np.array([d for _, _, d in near])
    tangent = [radius * math.tan(math.radians(min(abs(turn), 150.0)) / 2.0) for turn, _ in ROUTE_LEGS]
    legs = []
    for i, (turn, length) in enumerate(ROUTE_LEGS):
        t_in = tangent[i] if i > 0 else 0.0
        t_out = tangent[i + 1] if i + 1 < len(ROUTE_LEGS) else 0.0
        m = (leg == i) & (along >= t_in) & (along <= length - t_out)
        if not m.any():
            continue
        sgn = 1.0 if turn > 0 else -1.0
        overshoot = max(0.0, float(np.max(-sgn * x[m]))) if i > 0 else float("nan")
        legs.append({"leg": i, "xte_rms_m": round(float(np.sqrt(np.mean(x[m] ** 2))), 1),
                     "xte_max_m": round(float(np.max(np.abs(x[m]))), 1),
                     "overshoot_m": round(overshoot, 1)})
    return {"mode": mode, "legs": legs}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=7.0)
    ap.add_argument("--radius", type=int, default=2000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not (0.5 <= args.speed <= 15.0 and 50 <= args.radius <= 30000):  # nan too
        print(f"bench_nav: error: --speed must be in 0.5..15 m/s and --radius in 50..30000 m, got "
              f"{args.speed:g} and {args.radius}", file=sys.stderr)
        return 2
    rows = [figures(m, args.speed, args.radius) for m in ("heading", "nav")]
    if args.json:
        print(json.dumps({"speed": args.speed, "radius": args.radius, "runs": rows}))
        return 0
    print(f"speed {args.speed} m/s, radius {args.radius} m, sea state 4, 0.5 kn current")
    print("| leg | turn | heading mode: XTE RMS / max [m] | overshoot [m] | NAV: XTE RMS / max [m] "
          "| overshoot [m] |")
    print("|---|---|---|---|---|---|")
    h, n = rows[0]["legs"], rows[1]["legs"]
    assert isinstance(h, list) and isinstance(n, list)
    for a, b in zip(h, n, strict=False):
        turn = ROUTE_LEGS[a["leg"]][0]
        print(f"| {a['leg']} | {turn:+.0f} | {a['xte_rms_m']} / {a['xte_max_m']} | {a['overshoot_m']} | "
              f"{b['xte_rms_m']} / {b['xte_max_m']} | {b['overshoot_m']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
