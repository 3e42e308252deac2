"""Closed-loop NAV runs for the tests: plant_emulator's container ship, a synthetic route and a plotter.

The plotter here is the tests' own (flat earth, north/east metres from the start): for the leg from waypoint i
to i + 1 it computes the cross-track error (positive right of the track), the track's bearing, bearing and
distance to the destination, the next leg's bearing, the arrival (circle) and perpendicular-passed bits, at
1 Hz as a plotter sends 129283 / 129284, and sequences to the next leg when the arrival circle is entered or
the perpendicular passed. The core steers with the fixed-point step (``firmware.core``) or,
``mode="heading"``, in heading mode as the crossing's navigator steers today (``stand/route.py``
``Navigator``, every 5 s: the bearing to the next waypoint, re-aimed when it drifts 1 deg, the next
waypoint from the wheel-over distance R tan(change / 2), turns in radius mode).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from firmware.core import Inputs, Outputs, State, io, reset, step
from firmware.design.config import design_for
from firmware.settings import DEFAULTS
from plant_emulator.plant import Plant, PlantConfig

WIRE = 1e-4
ROT = 3.125e-8
KNOT = 1852.0 / 3600.0


def bearing(dn: float, de: float) -> float:
    return math.atan2(de, dn) % (2 * math.pi)


def wire(a: float) -> int:
    return int(round((a % (2 * math.pi)) / WIRE)) % io.HEADING_FULL


@dataclass
class Plotter:
    """The tests' chart plotter over a route of (north, east) waypoints."""

    route: list[tuple[float, float]]
    arrival_radius: float = 185.0
    leg: int = 0  # the leg from route[leg] to route[leg + 1]
    ended: bool = False

    def track(self, n: float, e: float) -> dict[str, float | int | bool]:
        a, b = self.route[self.leg], self.route[self.leg + 1]
        btk = bearing(b[0] - a[0], b[1] - a[1])
        dn, de = n - a[0], e - a[1]
        xte = dn * -math.sin(btk) + de * math.cos(btk)  # right of the track positive
        along_left = (b[0] - n) * math.cos(btk) + (b[1] - e) * math.sin(btk)
        dist = math.hypot(b[0] - n, b[1] - e)
        arrival = dist <= self.arrival_radius
        perp = along_left <= 0.0
        last = self.leg + 2 >= len(self.route)
        if (arrival or perp) and not last:
            self.leg += 1
            return self.track(n, e)
        out: dict[str, float | int | bool] = {
            "xte": xte, "btk": btk, "bwp": bearing(b[0] - n, b[1] - e), "dist": dist,
            "arrival": (io.NAV_ARRIVAL if arrival else 0) | (io.NAV_PERPENDICULAR if perp else 0),
            "bnx": 0.0, "bnx_ok": False, "leg": self.leg, "along_left": along_left,
        }
        if not last:
            c = self.route[self.leg + 2]
            out["bnx"] = bearing(c[0] - b[0], c[1] - b[1])
            out["bnx_ok"] = True
        return out


@dataclass
class Run:
    t: list[float] = field(default_factory=list)
    north: list[float] = field(default_factory=list)
    east: list[float] = field(default_factory=list)
    xte: list[float] = field(default_factory=list)  # the plotter's, m
    leg: list[int] = field(default_factory=list)
    mode: list[int] = field(default_factory=list)
    alarms: list[int] = field(default_factory=list)
    heading: list[float] = field(default_factory=list)
    ntr: list[int] = field(default_factory=list)
    hts: list[int] = field(default_factory=list)


def run(route: list[tuple[float, float]], speed: float = 7.0, seconds: float = 1800.0, sea: int = 4,
        current_kn: float = 0.5, current_set: float | None = None, radius: int = 1000, seed: int = 19,
        mode: str = "nav", lose_position_at: float | None = None,
        cmds: dict[int, tuple[int, int]] | None = None,
        settings_changes: dict[str, int] | None = None, bank: str = "linearized",
        cfg_changes: dict[str, object] | None = None, twin: bool = False,
        wave_model: str = "gauss-markov", speed_orders: dict[float, float] | None = None,
        arrival_radius: float = 185.0, probe: Callable[[int, State, object], None] | None = None) -> Run:
    """Steer the route; ``current_set`` default: across the first leg, to starboard of it. The NAV figures
    were designed on the sea before issue 12's sea model (``wave_model`` "gauss-markov"; on the realistic
    "resonator" sea the straight leg at 10.5 m/s keeps 12.4 m RMS, not 10: seamodel's report).
    ``speed_orders``: the telegraph's new speed (m/s) at these times (s), as a scenario's speed events;
    ``arrival_radius``: the plotter's (m); ``probe(k, st, plant_state)`` after each tick (analysis)."""
    a, b = route[0], route[1]
    btk0 = bearing(b[0] - a[0], b[1] - a[1])
    sc = {"rudder_limit": 1745, "gear_rate": 50, "weather": 8, "radius": radius}
    sc.update(settings_changes or {})
    d = design_for(bank, settings=DEFAULTS.with_changes(**sc))
    cfg, st, inp, out = d.config, State(), Inputs(), Outputs()
    for name, value in (cfg_changes or {}).items():
        setattr(cfg, name, value)
    reset(cfg, st, 0)
    step_fn = step
    if twin:  # the float twin behind the core's call (firmware/twin_core.py)
        from firmware.twin_core import TwinCore

        step_fn = TwinCore(d).step
    cs = btk0 + math.pi / 2 if current_set is None else current_set
    plant = Plant(PlantConfig(model="container", steering="mss", speed=speed, heading=btk0, sea=sea,
                              seed=seed, wave_model=wave_model,
                              current_set=cs % (2 * math.pi), current_drift=current_kn * KNOT))
    plotter = Plotter(route, arrival_radius)
    r = Run()
    n_ticks = int(seconds / d.ts)
    per_s = int(round(1.0 / d.ts))
    s = plant.state
    cmds = dict(cmds or {})
    orders = {int(round(ts / d.ts)): v for ts, v in (speed_orders or {}).items()}
    target = 1  # the navigator's next waypoint (heading mode)
    ordered: float | None = None
    for k in range(n_ticks):
        for f in ("heading_fresh", "rot_fresh", "stw_fresh", "rudder_fresh", "xte_fresh", "nav_fresh"):
            setattr(inp, f, 0)
        for rd in plant.sensor_readings():
            v = rd.values
            if rd.kind == "gyro" and not math.isnan(v["heading"]):
                inp.heading, inp.heading_fresh = int(round(v["heading"] / WIRE)) % io.HEADING_FULL, 1
                inp.rot, inp.rot_fresh = int(round(v["rot"] / ROT)), 1
            elif rd.kind == "log":
                inp.stw, inp.stw_fresh = max(0, int(round(v["stw"] * 100))), 1
            elif rd.kind == "rudder":
                inp.rudder, inp.rudder_fresh = int(round(v["angle"] / WIRE)), 1
        tr = plotter.track(s.north, s.east)
        t = k * d.ts
        lost = lose_position_at is not None and t >= lose_position_at
        if k % per_s == 0 and not lost:
            inp.xte, inp.xte_fresh = int(round(float(tr["xte"]) * 100)), 1
            inp.btk, inp.bwp = wire(float(tr["btk"])), wire(float(tr["bwp"]))
            inp.dwp = int(round(float(tr["dist"]) * 100))
            inp.bnx, inp.bnx_ok = wire(float(tr["bnx"])), 1 if tr["bnx_ok"] else 0
            inp.arrival = int(tr["arrival"])
            inp.nav_fresh = 1
        inp.cmd, inp.cmd_arg = io.CMD_NONE, 0
        if k == 5:
            inp.cmd = io.CMD_ENGAGE
        elif k == 20 and mode == "nav":
            inp.cmd = io.CMD_NAV
        elif k == 15:
            inp.cmd, inp.cmd_arg = io.CMD_SET_HEADING, wire(btk0)
        elif k == 18 and mode == "heading":
            inp.cmd, inp.cmd_arg = io.CMD_SET_TURN_MODE, io.TURN_RADIUS
        elif mode == "heading" and k > 20 and k % (5 * per_s) == 0 and target < len(route):
            # the navigator: the bearing to the target waypoint; the next one inside the wheel-over distance
            wn, we = route[target]
            dist = math.hypot(wn - s.north, we - s.east)
            if dist < _wheel_over_m(route, target, radius):
                target += 1
            if target < len(route):
                wn, we = route[target]
                b = bearing(wn - s.north, we - s.east)
                if ordered is None or abs(math.remainder(b - ordered, 2 * math.pi)) >= math.radians(1.0):
                    ordered = b
                    inp.cmd, inp.cmd_arg = io.CMD_SET_HEADING, wire(b)
        if k in cmds:
            inp.cmd, inp.cmd_arg = cmds[k]
        step_fn(cfg, st, inp, out)
        order = out.rudder_order * WIRE if out.rudder_order_valid else None
        s = plant.step(order, speed_order=speed if k == 0 else orders.get(k))
        if probe is not None:
            probe(k, st, s)
        r.t.append(t)
        r.north.append(s.north)
        r.east.append(s.east)
        r.xte.append(float(tr["xte"]))
        r.leg.append(int(tr["leg"]))
        r.mode.append(out.mode)
        r.alarms.append(out.alarms)
        r.heading.append(s.heading)
        r.ntr.append(st.ntr)
        r.hts.append(out.heading_to_steer)
    return r


def _wheel_over_m(route: list[tuple[float, float]], i: int, radius: float) -> float:
    """The navigator's distance from waypoint i at which it orders the next leg (stand/route.py)."""
    if i >= len(route) - 1:
        return 200.0
    a, b, c = route[i - 1], route[i], route[i + 1]
    change = abs(math.remainder(bearing(c[0] - b[0], c[1] - b[1]) - bearing(b[0] - a[0], b[1] - a[1]),
                                2 * math.pi))
    d_in = math.hypot(b[0] - a[0], b[1] - a[1])
    d_out = math.hypot(c[0] - b[0], c[1] - b[1])
    wheel_over = radius * math.tan(min(change, math.radians(150.0)) / 2.0)
    return max(185.0, min(wheel_over, 0.45 * d_in, 0.45 * d_out))


def fit_radius(xs: list[float], ys: list[float]) -> float:
    """Least-squares circle (Kasa) through the points: its radius."""
    import numpy as np

    x, y = np.array(xs), np.array(ys)
    a = np.c_[2 * x, 2 * y, np.ones_like(x)]
    c, *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    return float(math.sqrt(c[2] + c[0] ** 2 + c[1] ** 2))
