"""Plain switching (the paper's: Config.bumpless = 0) against bumpless switching (the default) at a switch.

With bumpless = 1 the integrator is re-seeded so that the rudder order is continuous at the switch; with
bumpless = 0 the new controller's gains act on the kept state, so the order jumps by
(Kp_new - Kp_old) e + (Kd_new - Kd_old) ed: the P and D terms change with the gains.
"""

from __future__ import annotations

import pytest
from coresim import Driver

from firmware.core import io
from firmware.settings import DEFAULTS

FINE = 1 << io.FINE_SHIFT


def _run_to_switch(bumpless: int) -> tuple[Driver, list[int], int, int]:
    """Engaged at the nominal point, mid-turn, then the speed log crosses to the next point's band.

    Returns the driver, the rudder orders of the last ticks before the switch and of the switch tick, and
    the error and error derivative (fine units) the switch tick's control law saw."""
    s = DEFAULTS.with_changes(hysteresis=0, dwell=0, bumpless=bumpless, law=0)
    d = Driver(settings=s)
    d.follow = True
    d.tick(io.CMD_ENGAGE)
    d.run(5)
    assert d.out.mode == io.MODE_AUTO and d.out.controller == 2
    d.tick(io.CMD_CHANGE_HEADING, 1745)  # 10 deg to starboard: a ramp, the error and its derivative grow
    orders = [d.run(1).rudder_order for _ in range(150)]
    assert d.out.mode == io.MODE_TURN
    d.stw = d.cfg.thr[2] + 1  # point 3's band: with hysteresis 0 and dwell 0 the switch is on this tick
    out = d.tick()
    assert out.controller == 3 and out.switches == 1
    return d, orders + [out.rudder_order], d.st.e_prev, d.st.ed


def test_bumpless_switch_keeps_the_order_continuous() -> None:
    d, orders, _, _ = _run_to_switch(1)
    assert orders[-1] == orders[-2]  # the re-seeded integrator gives the previous output exactly
    assert abs(orders[-2] - orders[-3]) <= 2


def test_plain_switch_bumps_by_the_change_of_the_p_and_d_terms() -> None:
    d, orders, e, ed = _run_to_switch(0)
    g = d.design.discrete
    # what changes at the switch: the P and D terms (the integrator keeps its value, one normal increment)
    bump = ((g[3].kp - g[2].kp) * e + (g[3].kd - g[2].kd) * ed) / FINE  # wire units (0.0001 rad)
    step = orders[-1] - orders[-2]
    normal = abs(orders[-2] - orders[-3])  # the tick-to-tick change of the order without a switch
    assert abs(bump) > 20 * max(1, normal)  # the bump is real, not the ramp's ordinary change
    assert step == pytest.approx(bump, abs=2 + normal)
    # and the same run with bumpless transfer differs only from the switch tick on
    d1, orders1, _, _ = _run_to_switch(1)
    assert orders1[:-1] == orders[:-1]
    assert abs(orders1[-1] - orders1[-2]) < abs(step) / 20


def test_plain_switching_keeps_the_integrator() -> None:
    """bumpless = 0: the switch tick integrates like any other (no re-seeding), in the Python core."""
    d0, _, _, _ = _run_to_switch(0)
    d1, _, _, _ = _run_to_switch(1)
    assert d0.st.integ != d1.st.integ
    assert d0.st.u != d1.st.u


def test_design_maps_the_setting() -> None:
    from firmware.design.config import design_for

    assert design_for("paper").config.bumpless == 1
    assert design_for("paper", settings=DEFAULTS.with_changes(bumpless=0)).config.bumpless == 0
