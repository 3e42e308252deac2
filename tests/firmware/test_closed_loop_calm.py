"""Calm-water rudder travel of the planned law (issue 12: <= 150 deg/h on both gears) from sensor noise alone.

The container ship with the `paper` gear (35 deg stops, 2.5 deg/s, no servo lag) at 7 m/s holding a course
in calm water, the gyro's rate of turn and the heading with the stand's sensor noise (0.01 deg/s and 0.05 deg
at 10 Hz, docs/firmware.md "What the sea gives the sensors"). Before calmlaw the damping Kd (r_r - r) put
the gyro's noise on the order (about 170 deg/h, the heading RMS 0.03 deg); the damping's rate error is now
low-passed over DAMP_TAU_S, 2 s (planned.planned_step, Config.rd).
"""

from __future__ import annotations

import math

import numpy as np
import paperplant  # the helper beside this file

from firmware.core import io as cio
from firmware.design.config import design_for
from firmware.design.sim import CoreController
from firmware.settings import DEFAULTS

SPEED = 7.0
HEADING_NOISE = math.radians(0.05)
ROT_NOISE = math.radians(0.01)


def _calm_hold(seconds: float = 1800.0, seed: int = 17) -> tuple[float, float]:
    """(rudder order travel per hour [deg/h], heading RMS [deg]) after the first 5 min of a straight hold."""
    design = design_for("linearized", settings=DEFAULTS.with_changes(gear_rate=25))
    assert design.config.law == cio.LAW_PLANNED
    ts = design.ts
    rng = np.random.default_rng(seed)
    ship = paperplant.ContainerPlant(SPEED, 0.0, gear="paper")
    ctl = CoreController(design)
    n = int(seconds / ts)
    skip = int(300.0 / ts)
    prev = None
    travel = 0.0
    sq = 0.0
    for k in range(n):
        cmd = cio.CMD_ENGAGE if k == 2 else 0
        psi = ship.psi + rng.normal(0.0, HEADING_NOISE)
        r = ship.r + rng.normal(0.0, ROT_NOISE)
        order = ctl.tick(psi, SPEED, ship.delta, cmd, 0, r)
        if order is not None:
            ship.order = order
            if k >= skip and prev is not None:
                travel += abs(order - prev)
            prev = order
        ship.advance(ts, 0.0)
        if k >= skip:
            sq += math.degrees(ship.psi) ** 2
    hours = (n - skip) * ts / 3600.0
    return math.degrees(travel) / hours, math.sqrt(sq / (n - skip))


def test_calm_water_rudder_travel_with_the_paper_gear() -> None:
    travel, rms = _calm_hold()
    # main (the damping on the raw gyro rate): 164 deg/h; now 45
    assert travel <= 100.0, travel
    assert rms <= 0.3, rms
