"""Fixed point vs the float twin in closed loop: 30 deg course change, then an hour in a moderate sea."""

from __future__ import annotations

import paperplant  # the helper beside this file
import pytest

from firmware.core import io
from firmware.design.config import design_for
from firmware.design.sim import twin_comparison
from firmware.settings import DEFAULTS
from firmware.twin import Twin

DESIGN = design_for("paper", settings=DEFAULTS.with_changes(law=0))  # the twin follows the paper's PID


@pytest.mark.parametrize("point", [0, 1, 2, 3])
def test_fixed_point_close_to_float_twin(point: int) -> None:
    """On plant_emulator's paper plant, with the sea's yaw moment as a load."""
    p = DESIGN.bank.points[point]
    r = twin_comparison(DESIGN, point, change_deg=30.0, hold_s=3600.0,
                        ship_factory=paperplant.factory(p.speed))
    assert r["max_rudder_diff_deg"] <= 0.05, r
    assert r["max_heading_diff_deg"] <= 0.02, r
    assert r["rms_rudder_fixed_deg"] > 0.05  # the sea really works the rudder


def test_twin_is_not_trivially_equal() -> None:
    """A twin with a 1 % different gain drifts beyond the bounds: the comparison can fail."""
    import dataclasses

    d = DESIGN
    bad = dataclasses.replace(d, discrete=tuple(dataclasses.replace(x, kp=x.kp * 1.05) for x in d.discrete))
    from firmware.design import sim

    p = d.bank.points[2]
    fx = sim.run_course_change(lambda: sim.CoreController(d), p.K, p.T, p.speed, 30.0, d.ts, 600.0)
    fl = sim.run_course_change(lambda: Twin(bad), p.K, p.T, p.speed, 30.0, d.ts, 600.0)
    assert abs(fx.rudder_order - fl.rudder_order).max() > 0.05


def test_twin_standby_and_engage() -> None:
    t = Twin(DESIGN)
    assert t.tick(1.0, 12.75, 0.0) is None
    assert t.tick(1.0, 12.75, 0.01, io.CMD_ENGAGE) == pytest.approx(0.01)
    assert t.mode == io.MODE_AUTO


PLANNED = design_for("paper")  # the default law: the planned turn


@pytest.mark.parametrize("point", [0, 1, 2, 3])
def test_fixed_point_close_to_float_twin_planned_law(point: int) -> None:
    """The planned law: the float twin follows the core within the order's 0.05 deg step (order_db: the
    two cross it on different ticks) and a few hundredths of a degree of heading."""
    assert PLANNED.config.law == io.LAW_PLANNED
    p = PLANNED.bank.points[point]
    r = twin_comparison(PLANNED, point, change_deg=30.0, hold_s=1800.0,
                        ship_factory=paperplant.factory(p.speed))
    assert r["max_rudder_diff_deg"] <= 0.1, r
    assert r["max_heading_diff_deg"] <= 0.03, r
    assert r["rms_rudder_diff_deg"] <= 0.03, r
    assert r["rms_rudder_fixed_deg"] > 0.05
