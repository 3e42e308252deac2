"""Design-time closed loop: a first-order Nomoto ship with the paper's steering machine, and a sea.

This is a *design check*, not the stand's plant (which is ``plant_emulator``, on the bus): the Nomoto model
K / (s (1 + T s)) of one working point (starboard-positive K), the steering machine of the paper's Fig. 3
(angle limit +-35 deg, rate limit 2.5 deg/s), an input disturbance (wind and current: a constant plus a slow
random walk, as an equivalent rudder angle) and first-order wave yaw added to the measured heading
(a sum of sinusoids over a Pierson-Moskowitz-like band; "moderate sea" = about 0.5 deg significant yaw).

The controller under test is either the fixed-point core (``CoreController``) or the float twin
(``TwinController``); both see the same plant, the same disturbances (seeded) and the same commands.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from firmware.core import Inputs, Outputs, State, reset, step
from firmware.core import io as cio

from .config import GEAR_MAX_DEG, GEAR_RATE_DEG_S, Design

TWO_PI = 2.0 * math.pi


@dataclass
class Sea:
    """Disturbances, precomputed per tick from a seed."""

    wave_yaw_deg: float = 0.0  # significant amplitude of the wave yaw added to the measured heading
    wind_rudder_deg: float = 0.0  # constant equivalent rudder disturbance
    walk_rudder_deg: float = 0.0  # random walk of the equivalent rudder disturbance, deg per sqrt(hour)
    seed: int = 1

    @staticmethod
    def calm() -> Sea:
        return Sea()

    @staticmethod
    def moderate(seed: int = 1) -> Sea:
        return Sea(wave_yaw_deg=0.5, wind_rudder_deg=1.0, walk_rudder_deg=1.0, seed=seed)

    def series(self, n: int, ts: float) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        t = np.arange(n) * ts
        waves = np.zeros(n)
        if self.wave_yaw_deg > 0:
            w = np.linspace(0.3, 1.2, 12)  # rad/s, encounter frequencies
            amp = np.exp(-((w - 0.6) ** 2) / 0.08)
            amp = amp / np.sqrt(np.sum(amp**2) / 2.0) * math.radians(self.wave_yaw_deg) / 2.0
            ph = rng.uniform(0, TWO_PI, w.size)
            waves = (amp[None, :] * np.sin(np.outer(t, w) + ph[None, :])).sum(axis=1)
        dist = np.full(n, math.radians(self.wind_rudder_deg))
        if self.walk_rudder_deg > 0:
            sig = math.radians(self.walk_rudder_deg) * math.sqrt(ts / 3600.0)
            dist = dist + np.cumsum(rng.normal(0.0, sig, n))
        return waves, dist


@dataclass
class NomotoShip:
    K: float  # starboard-positive, 1/s
    T: float
    psi: float = 0.0  # rad
    r: float = 0.0  # rad/s
    delta: float = 0.0  # rudder angle, rad
    order: float = 0.0  # last rudder order, rad
    substeps: int = 2
    gear_max: float = math.radians(GEAR_MAX_DEG)
    gear_rate: float = math.radians(GEAR_RATE_DEG_S)

    def advance(self, ts: float, disturbance: float) -> None:
        h = ts / self.substeps
        ex = math.exp(-h / self.T)
        dmax = self.gear_rate * h
        target = max(-self.gear_max, min(self.gear_max, self.order))
        for _ in range(self.substeps):
            self.delta += max(-dmax, min(dmax, target - self.delta))
            u = self.K * (self.delta + disturbance)
            self.psi += u * h + (self.r - u) * self.T * (1.0 - ex)
            self.r = u + (self.r - u) * ex


class CoreController:
    """The fixed-point core behind a float interface (wire-unit conversion = what the HAL does)."""

    def __init__(self, design: Design) -> None:
        self.cfg = design.config
        self.st = State()
        self.inp = Inputs()
        self.out = Outputs()
        reset(self.cfg, self.st, 0)

    def tick(self, heading: float, stw: float, rudder: float, cmd: int = 0, arg: int = 0,
             rot: float | None = None) -> float | None:
        i = self.inp
        if rot is not None:
            i.rot = max(-2**31, min(2**31 - 1, int(round(rot / 3.125e-8))))
            i.rot_fresh = 1
        else:
            i.rot_fresh = 0
        i.heading = int(round((heading % TWO_PI) / 1e-4)) % cio.HEADING_FULL
        i.heading_fresh = 1
        i.stw = max(0, min(65535, int(round(stw * 100))))
        i.stw_fresh = 1
        i.rudder = max(-32767, min(32767, int(round(rudder / 1e-4))))
        i.rudder_fresh = 1
        i.cmd = cmd
        i.cmd_arg = arg
        step(self.cfg, self.st, i, self.out)
        if not self.out.rudder_order_valid:
            return None
        return self.out.rudder_order * 1e-4

    @property
    def setpoint(self) -> float:
        return self.out.setpoint * 1e-4

    @property
    def controller(self) -> int:
        return self.out.controller


@dataclass
class RunResult:
    t: np.ndarray
    heading: np.ndarray  # true heading change from the start, deg (unwrapped)
    rudder_order: np.ndarray  # deg
    rudder: np.ndarray  # deg
    setpoint: np.ndarray  # deg, relative to the start
    limit_deg: float
    extra: dict[str, float] = field(default_factory=dict)


def run_course_change(
    make_controller: Callable[[], object],
    K: float,
    T: float,
    speed: float,
    change_deg: float,
    ts: float,
    duration: float,
    sea: Sea | None = None,
    start_deg: float = 10.0,
    engage_tick: int = 2,
    change_tick: int = 10,
    limit_deg: float = 20.0,
    ship_factory: Callable[[float], NomotoShip] | None = None,
    gyro_rate: bool = True,
) -> RunResult:
    """Engage, then a course change of ``change_deg`` (CHANGE_HEADING), then hold for the rest.

    ``ship_factory(psi0)`` may supply another plant with the NomotoShip interface (``psi``, ``delta``,
    ``order``, ``advance(ts, disturbance)``), e.g. an adapter of plant_emulator's paper plant in the tests.
    ``gyro_rate``: the controller also gets the ship's rate of turn ``ship.r`` (rad/s) when it has one.
    """
    ctl = make_controller()
    sea = sea or Sea.calm()
    n = int(round(duration / ts))
    waves, dist = sea.series(n, ts)
    if ship_factory is None:
        ship = NomotoShip(K, T, psi=math.radians(start_deg))
    else:
        ship = ship_factory(math.radians(start_deg))
    hd: list[float] = []
    ro: list[float] = []
    rr: list[float] = []
    sp: list[float] = []
    arg = int(round(math.radians(change_deg) / 1e-4))
    psi0 = ship.psi
    wl = waves.tolist()
    dl = dist.tolist()
    tick = ctl.tick  # type: ignore[attr-defined]
    for k in range(n):
        cmd, a = 0, 0
        if k == engage_tick:
            cmd = cio.CMD_ENGAGE
        elif k == change_tick:
            cmd, a = cio.CMD_CHANGE_HEADING, arg
        rot = getattr(ship, "r", None) if gyro_rate else None
        order = tick(ship.psi + wl[k], speed, ship.delta, cmd, a, rot) if rot is not None else tick(
            ship.psi + wl[k], speed, ship.delta, cmd, a)
        if order is not None:
            ship.order = order
        ship.advance(ts, dl[k])
        hd.append(ship.psi - psi0)
        ro.append(ship.order)
        rr.append(ship.delta)
        sp.append(ctl.setpoint - psi0)  # type: ignore[attr-defined]
    spa = np.asarray(sp)
    return RunResult(np.arange(n) * ts, np.degrees(hd), np.degrees(ro), np.degrees(rr),
                     np.degrees((spa + math.pi) % TWO_PI - math.pi), limit_deg)


def step_metrics(res: RunResult, change_deg: float, band_deg: float = 1.0) -> dict[str, float]:
    """Overshoot (deg beyond the target), settling time into +-band, rudder use."""
    h = res.heading
    sgn = 1.0 if change_deg >= 0 else -1.0
    over = max(0.0, float(np.max(sgn * (h - change_deg))))
    outside = np.nonzero(np.abs(h - change_deg) > band_deg)[0]
    settle = float(res.t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < h.size else (
        float("inf") if outside.size else 0.0)
    return {
        "overshoot_deg": over,
        "settling_s": settle,
        "max_rudder_deg": float(np.max(np.abs(res.rudder_order))),
        "rudder_travel_deg": float(np.sum(np.abs(np.diff(res.rudder)))),
        "rms_rudder_deg": float(np.sqrt(np.mean(res.rudder_order**2))),
    }


def twin_comparison(design: Design, point: int, change_deg: float = 30.0, hold_s: float = 3600.0,
                    turn_s: float = 900.0, sea: Sea | None = None,
                    ship_factory: Callable[[float], NomotoShip] | None = None) -> dict[str, float]:
    """Fixed-point core vs float twin in the same closed loop: a course change, then heading keeping in a
    moderate sea. Returns the largest differences of rudder order and heading (deg) and both rudder RMS.
    ``ship_factory`` as in :func:`run_course_change` (called once per run)."""
    from firmware.twin import Twin

    p = design.bank.points[point]
    sea = sea or Sea.moderate(seed=100 + point)
    dur = turn_s + hold_s
    fx = run_course_change(lambda: CoreController(design), p.K, p.T, p.speed, change_deg, design.ts, dur, sea,
                           ship_factory=ship_factory)
    fl = run_course_change(lambda: Twin(design), p.K, p.T, p.speed, change_deg, design.ts, dur, sea,
                           ship_factory=ship_factory)
    dr = np.abs(fx.rudder_order - fl.rudder_order)
    dh = np.abs(fx.heading - fl.heading)
    hold = fx.t >= turn_s
    return {
        "point": float(point),
        "max_rudder_diff_deg": float(np.max(dr)),
        "max_heading_diff_deg": float(np.max(dh)),
        "rms_rudder_diff_deg": float(np.sqrt(np.mean(dr**2))),
        "max_rudder_diff_hold_deg": float(np.max(dr[hold])),
        "max_heading_diff_hold_deg": float(np.max(dh[hold])),
        "rms_rudder_fixed_deg": float(np.sqrt(np.mean(fx.rudder_order[hold] ** 2))),
        "rms_rudder_float_deg": float(np.sqrt(np.mean(fl.rudder_order[hold] ** 2))),
        "rms_heading_err_deg": float(np.sqrt(np.mean((fx.heading[hold] - change_deg) ** 2))),
    }
