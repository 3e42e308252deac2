"""The planned law in closed loop (issue 12): 10-180 deg course changes with <= 0.5 deg overshoot.

On plant_emulator's paper plant (paper bank, its gear) at all four working points and on the nonlinear
container ship with its 10 deg ``mss`` gear (``linearized`` bank, rudder limit at the gear's stops), both with
the gyro's rate of turn; the paper's PID beside it on the container (it overshoots there).
"""

from __future__ import annotations

import paperplant  # the helper beside this file
import pytest

from firmware.design.config import design_for
from firmware.design.sim import CoreController, run_course_change, step_metrics
from firmware.settings import DEFAULTS

PAPER = design_for("paper")  # the default law: planned
CONTAINER = design_for("linearized", settings=DEFAULTS.with_changes(rudder_limit=1745))
CONTAINER_PID = design_for("linearized", settings=DEFAULTS.with_changes(rudder_limit=1745, law=0))


def _run(design, point: int, change: float, container: bool, duration: float):  # type: ignore[no-untyped-def]
    p = design.bank.points[point]
    fac = paperplant.container_factory(p.speed) if container else paperplant.factory(p.speed)
    res = run_course_change(lambda: CoreController(design), p.K, p.T, p.speed, change, design.ts, duration,
                            ship_factory=fac, limit_deg=10.0 if container else 20.0)
    return res, step_metrics(res, change)


@pytest.mark.parametrize("point", [0, 1, 2, 3])
@pytest.mark.parametrize("change", [10.0, 90.0, 180.0, -45.0])
def test_paper_plant_planned_turns(point: int, change: float) -> None:
    assert PAPER.config.law == 1
    res, m = _run(PAPER, point, change, False, 2400.0)
    assert m["overshoot_deg"] <= 0.5, m
    assert abs(res.heading[-1] - change) < 0.5
    assert min(res.heading * (1 if change > 0 else -1)) > -0.5, "turned the other way first"


@pytest.mark.parametrize("point", [0, 2, 3])
@pytest.mark.parametrize("change", [10.0, 45.0, 90.0, 180.0])
def test_container_planned_turns(point: int, change: float) -> None:
    res, m = _run(CONTAINER, point, change, True, 1500.0)
    assert m["overshoot_deg"] <= 0.5, m
    assert abs(res.heading[-1] - change) < 0.5
    assert m["max_rudder_deg"] <= 10.0 + 1e-9


def test_container_paper_pid_overshoots_where_the_planned_law_does_not() -> None:
    _, pid = _run(CONTAINER_PID, 2, 90.0, True, 1500.0)
    _, planned = _run(CONTAINER, 2, 90.0, True, 1500.0)
    assert pid["overshoot_deg"] > 1.0 > 0.5 >= planned["overshoot_deg"]


@pytest.mark.parametrize("ts", [0.05, 0.5, 1.0])
@pytest.mark.parametrize("point", [0, 3])
def test_planned_law_at_other_task_periods(ts: float, point: int) -> None:
    d = design_for("paper", ts=ts)
    p = d.bank.points[point]
    res = run_course_change(lambda: CoreController(d), p.K, p.T, p.speed, 30.0, ts, 900.0,
                            engage_tick=2, change_tick=5, ship_factory=paperplant.factory(p.speed))
    m = step_metrics(res, 30.0)
    # at Ts = 1 s the fast paper ship (T = 33 s at point 4) is sampled coarsely: the paper law's bound there
    assert m["overshoot_deg"] <= (0.5 if ts < 1.0 else 1.0), m
    assert abs(res.heading[-1] - 30.0) < 0.5


def _helm_turn(design, change_deg: float, hold_s: float = 1200.0,  # type: ignore[no-untyped-def]
               after_s: float = 1500.0) -> tuple[float, float]:
    """A weather helm fixed in the earth frame: the disturbance (an equivalent rudder angle) is
    1.5 deg cos(psi - 240 deg), so the helm the ship needs is +1.5 deg on 060 and -0.88 deg on 186. Engage
    on 060, hold ``hold_s`` (the integrator builds the helm), turn ``change_deg``; returns (overshoot, final
    error) in deg, on the linearized bank's point 2 model (5.6 m/s) with the 10 deg gear at 5 deg/s."""
    import math

    from firmware.core import io as cio
    from firmware.design.sim import NomotoShip

    p = design.bank.points[1]
    ship = NomotoShip(p.K, p.T, psi=math.radians(60.0), gear_max=math.radians(10.0),
                      gear_rate=math.radians(5.0))
    ctl = CoreController(design)
    ts = design.ts
    n_hold = int(hold_s / ts)
    n = n_hold + int(after_s / ts)
    arg = int(round(math.radians(change_deg) / 1e-4))
    target = 60.0 + change_deg
    peak = -1e9
    psi_deg = 60.0
    for k in range(n):
        cmd, a = 0, 0
        if k == 2:
            cmd = cio.CMD_ENGAGE
        elif k == n_hold:
            cmd, a = cio.CMD_CHANGE_HEADING, arg
        order = ctl.tick(ship.psi, p.speed, ship.delta, cmd, a, ship.r)
        if order is not None:
            ship.order = order
        ship.advance(ts, math.radians(1.5) * math.cos(ship.psi - math.radians(240.0)))
        psi_deg = math.degrees(ship.psi)
        if k > n_hold:
            peak = max(peak, (psi_deg - target) * (1 if change_deg > 0 else -1))
    return peak, psi_deg - target


@pytest.mark.parametrize("change", [126.0, 90.0, 180.0])
def test_the_weather_helm_follows_the_heading_through_a_long_turn(change: float) -> None:
    """law-turn: the integrator (the weather helm) is fixed in the earth frame and resolved at the heading.
    Before, it was held through the turn at the old heading's value: +1.5 deg still on at the new heading
    where the ship needs -0.88 deg (126 deg) or -1.5 deg (180 deg): the ship overshot 0.53 deg (90), 0.83
    (126), 1.05 (180); now 0.06."""
    overshoot, final = _helm_turn(CONTAINER, change)
    assert overshoot <= 0.3, overshoot
    assert abs(final) < 0.2


PAPER_35 = design_for("paper", settings=DEFAULTS.with_changes(rudder_limit=6109))  # the paper gear's stops


@pytest.mark.parametrize("change", [10.0, 45.0, 90.0])
def test_paper_plant_at_harbour_speed_with_the_rudder_limit_at_the_gears_stops(change: float) -> None:
    """calmlaw (issue 12 item 2, law-turns-paper-plant-040): the paper plant at 0.4 U_nom (5.1 m/s, below its
    first point: T = 6.6 s) with the rudder limit at its gear's 35 deg stops. The reference's a_max asked for
    0.3 of the rudder limit (10.5 deg) of acceleration feedforward at the start of the braking, which the
    2.5 deg/s gear reached after 4.2 s of a braking that lasts 8.8 s: the ship braked late and overshot
    0.45 / 0.68 / 0.66 deg (10 / 45 / 90 deg). a_max is now capped per point (design accel_cap) so that the
    gear gets there within 0.2 of the braking time: 0.14 / 0.21 / 0.22."""
    p = PAPER_35.bank.points[0]
    res = run_course_change(lambda: CoreController(PAPER_35), p.K, p.T, 5.1, change, PAPER_35.ts, 900.0,
                            ship_factory=paperplant.factory(5.1), limit_deg=35.0)
    m = step_metrics(res, change)
    assert m["overshoot_deg"] <= 0.3, m
    assert abs(res.heading[-1] - change) < 0.5


def test_container_turn_while_the_ship_slows() -> None:
    """Issue 12, the crossing's start in calm water: the -30.4 deg change ordered 5 s after the telegraph
    went from 7.0 m/s to harbour speed (2.8 m/s), on the nonlinear container ship with its 10 deg gear. The
    brake is planned with a_max at the speed the ship will have when it has braked (planned._brake_accel):
    within the calm goal's 0.5 deg (main: 0.85 deg; the reference reached its target at 0.12 deg/s)."""
    import math

    from firmware.core import io as cio
    from firmware.design.sim import CoreController
    from plant_emulator import container

    ctl = CoreController(CONTAINER)
    ship = container.ContainerShip(speed=7.0, heading=0.0, gear="mss")
    rpm = container.rpm_for_speed(2.8)
    arg = int(round(math.radians(-30.4) / 1e-4))
    order = 0.0
    heading = []
    for k in range(7000):
        cmd, a = (cio.CMD_ENGAGE, 0) if k == 2 else (cio.CMD_CHANGE_HEADING, arg) if k == 50 else (0, 0)
        psi = float(ship.state[container.IPSI])
        o = ctl.tick(psi, float(ship.state[container.IU]), float(ship.gear.angle), cmd, a,
                     float(ship.state[container.IR]))
        if o is not None:
            order = o
        ship.step(0.1, order, rpm)
        heading.append(math.degrees(psi))
    assert float(ship.state[container.IU]) < 3.2  # it slowed to harbour speed
    overshoot = max(-30.4 - h for h in heading[50:])
    assert overshoot <= 0.5, overshoot
    assert abs(heading[-1] + 30.4) < 0.5
