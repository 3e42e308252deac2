"""Turns by radius in closed loop (issue 12): the container ship's track keeps the set radius within 10 %.

The nonlinear container ship with its 10 deg ``mss`` gear (``linearized`` bank, rudder limit at the gear's
stops), the speed log giving its surge speed, the gyro its rate of turn: a 170 deg change in radius mode,
the radius measured from the track (a least-squares circle through the positions of the middle 40 % of the
turn, the steady part).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware.core import io as cio
from firmware.design.config import design_for
from firmware.design.sim import CoreController
from firmware.settings import DEFAULTS
from plant_emulator import container

DESIGN = design_for("linearized", settings=DEFAULTS.with_changes(rudder_limit=1745))


def fit_radius(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares circle (Kasa) through the points: its radius."""
    a = np.c_[2 * x, 2 * y, np.ones_like(x)]
    c, *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    return float(math.sqrt(c[2] + c[0] ** 2 + c[1] ** 2))


def run(speed: float, commands: dict[int, tuple[int, int]], duration: float = 1500.0,
        ts: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, unwrapped heading deg from the start) of a run with ``commands`` {tick: (cmd, arg)}."""
    ctl = CoreController(DESIGN)
    ship = container.ContainerShip(speed=speed, heading=0.0, gear="mss")
    order = 0.0
    xs, ys, hs = [], [], []
    for k in range(int(duration / ts)):
        cmd, arg = commands.get(k, (0, 0))
        s = ship.state
        o = ctl.tick(float(s[container.IPSI]), float(s[container.IU]), ship.gear.angle, cmd, arg,
                     float(s[container.IR]))
        if o is not None:
            order = o
        ship.step(ts, order)
        xs.append(float(s[container.IX_]))
        ys.append(float(s[container.IY_]))
        hs.append(float(s[container.IPSI]))
    return np.array(xs), np.array(ys), np.degrees(np.array(hs))


@pytest.mark.parametrize("speed", [5.0, 8.0])
@pytest.mark.parametrize("radius", [1000, 3000])
def test_radius_turn_keeps_the_set_radius(speed: float, radius: int) -> None:
    change = 170.0
    x, y, h = run(speed, {2: (cio.CMD_ENGAGE, 0), 4: (cio.CMD_SET_RADIUS, radius),
                          6: (cio.CMD_SET_TURN_MODE, cio.TURN_RADIUS),
                          10: (cio.CMD_CHANGE_HEADING, int(round(math.radians(change) / 1e-4)))},
                  duration=1500.0 if radius < 3000 or speed > 6 else 2400.0)
    steady = (h > 0.3 * change) & (h < 0.7 * change)
    assert steady.sum() > 100
    r = fit_radius(x[steady], y[steady])
    assert abs(r - radius) <= 0.1 * radius, r
    assert abs(h[-1] - change) < 0.5 and h.max() - change <= 0.5


def test_rate_mode_turns_on_its_own_radius() -> None:
    """Without the radius mode the same order turns at the preset rate (0.3 deg/s): another radius."""
    x, y, h = run(8.0, {2: (cio.CMD_ENGAGE, 0), 4: (cio.CMD_SET_RADIUS, 3000),
                        10: (cio.CMD_CHANGE_HEADING, int(round(math.radians(170.0) / 1e-4)))})
    steady = (h > 0.3 * 170) & (h < 0.7 * 170)
    assert abs(fit_radius(x[steady], y[steady]) - 3000) > 300


@pytest.mark.parametrize(("cmd", "sgn"), [(cio.CMD_SET_HEADING_PORT, -1), (cio.CMD_SET_HEADING_STBD, 1)])
def test_container_turns_the_commanded_way(cmd: int, sgn: int) -> None:
    """An absolute heading 200 deg to starboard (160 deg to port the short way), ordered either way."""
    target = int(round(math.radians(200.0) / 1e-4))
    _, _, h = run(8.0, {2: (cio.CMD_ENGAGE, 0), 10: (cmd, target)}, duration=1800.0)
    want = 200.0 if sgn > 0 else -160.0
    assert min(sgn * h) > -0.5, "turned the other way first"
    assert abs(h[-1] - want) < 0.5
    assert float(np.max(sgn * (h - want))) <= 0.5, "overshoot"
