"""Figures: the speed a ship makes in a seaway on the engine telegraph against the speed-through-water order,
side by side, for each sea state of the plant's table (its own wind), in one run.

    .venv/bin/python bench/bench_seaway_speed.py [--minutes 30] [--order 6.3] [--states 0,4,6,7,9]

Container ship (MSS), heading 045 held by a simple rudder law (no autopilot: the figure is the engine's),
wind from 000, seed 4. It prints the mean speed through water over the last 10 minutes and the rpm order at
the end. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from plant_emulator.plant import Plant, PlantConfig  # noqa: E402


def cruise(order: str, state: int, speed: float, seconds: float, wind: float | None) -> tuple[float, float]:
    p = Plant(PlantConfig(model="container", sea=state, wind_speed=wind, seed=4, speed=speed,
                          heading=math.radians(45)))
    p.step(0.0, **{order: speed})
    n = int(seconds / p.h)
    tail = min(n, int(600 / p.h))
    acc = 0.0
    for k in range(n):
        e = (math.radians(45) - p.state.heading + math.pi) % (2 * math.pi) - math.pi
        p.step(max(-0.35, min(0.35, 2.0 * e - 20.0 * p.state.rot)))
        if k >= n - tail:
            acc += p.state.stw
    return acc / tail, p.engine.rpm_order


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--order", type=float, default=6.3, help="speed order, m/s (default 6.3 = 0.9 U_nom)")
    ap.add_argument("--states", default="0,4,6,7,9")
    ap.add_argument("--wind", type=float, help="an explicit wind, m/s, for every state")
    a = ap.parse_args()
    print(f"order {a.order:g} m/s, {a.minutes:g} min; mean STW of the last 10 min [m/s] "
          "(rpm order at the end)")
    print("| sea state | telegraph (speed_order) | speed-through-water order (stw_order) |")
    print("|---|---|---|")
    for s in (int(x) for x in a.states.split(",")):
        t, tr = cruise("speed_order", s, a.order, 60 * a.minutes, a.wind)
        g, gr = cruise("stw_order", s, a.order, 60 * a.minutes, a.wind)
        print(f"| {s} | {t:.2f} ({tr:.1f} rpm) | {g:.2f} ({gr:.1f} rpm) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
