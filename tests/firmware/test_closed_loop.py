"""Closed loop on the paper plant (plant_emulator.nomoto) at all four working points, 10/30/90 deg changes.

With the setpoint path: overshoot <= 1 deg and the rudder never beyond its limit. The paper's 1-DOF design is
run beside it (its overshoot is what the setpoint path removes). The same runs on the design-time plant of
firmware/design/sim.py (the figures in docs/firmware.md) must agree with the paper plant.
"""

from __future__ import annotations

import math

import paperplant  # the helper beside this file
import pytest

from firmware.design.config import design_for
from firmware.design.sim import CoreController, run_course_change, step_metrics
from firmware.settings import DEFAULTS

DURATION = 1000.0


PAPER_LAW = DEFAULTS.with_changes(law=0)  # the paper's PID (test_closed_loop_planned.py: the planned law)
DESIGN_2DOF = design_for("paper", settings=PAPER_LAW)
DESIGN_1DOF = design_for("paper", settings=PAPER_LAW.with_changes(two_dof=0))


def _run(design, point: int, change: float, paper_plant: bool = True):  # type: ignore[no-untyped-def]
    p = design.bank.points[point]
    factory = paperplant.factory(p.speed) if paper_plant else None
    res = run_course_change(lambda: CoreController(design), p.K, p.T, p.speed, change, design.ts, DURATION,
                            ship_factory=factory)
    return res, step_metrics(res, change)


@pytest.mark.parametrize("point", [0, 1, 2, 3])
@pytest.mark.parametrize("change", [10.0, 30.0, 90.0])
def test_course_change_without_overshoot(point: int, change: float) -> None:
    res, m = _run(DESIGN_2DOF, point, change)
    limit = DESIGN_2DOF.config.rudder_limit * 1e-4
    assert m["overshoot_deg"] <= 1.0, m
    assert m["max_rudder_deg"] <= math.degrees(limit) + 1e-9
    assert abs(res.heading[-1] - change) < 1.0, "settled at the new heading"
    assert m["settling_s"] < DURATION


@pytest.mark.parametrize("point", [0, 3])
def test_course_change_to_port(point: int) -> None:
    _, m = _run(DESIGN_2DOF, point, -30.0)
    assert m["overshoot_deg"] <= 1.0


@pytest.mark.parametrize("point", [0, 1, 2, 3])
def test_paper_1dof_design_overshoots(point: int) -> None:
    """The paper's design (no setpoint path) overshoots: the comparison is meaningful."""
    _, m = _run(DESIGN_1DOF, point, 30.0)
    assert m["overshoot_deg"] > 1.0


def test_design_sim_agrees_with_paper_plant() -> None:
    for point in range(4):
        a, _ = _run(DESIGN_2DOF, point, 30.0, paper_plant=True)
        b, _ = _run(DESIGN_2DOF, point, 30.0, paper_plant=False)
        assert abs(a.heading - b.heading).max() < 0.05
        assert abs(a.rudder_order - b.rudder_order).max() < 0.05


@pytest.mark.parametrize("ts", [0.05, 0.5, 1.0])
@pytest.mark.parametrize("point", [0, 3])
def test_other_task_periods(ts: float, point: int) -> None:
    d = design_for("paper", ts=ts, settings=PAPER_LAW)
    p = d.bank.points[point]
    res = run_course_change(lambda: CoreController(d), p.K, p.T, p.speed, 30.0, ts, 700.0,
                            engage_tick=2, change_tick=5, ship_factory=paperplant.factory(p.speed))
    m = step_metrics(res, 30.0)
    assert m["overshoot_deg"] <= 1.0
    assert abs(res.heading[-1] - 30.0) < 1.0
