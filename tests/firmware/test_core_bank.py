"""Speed scheduling: the paper's thresholds, hysteresis, dwell, bumpless transfer, switch counting."""

from __future__ import annotations

import random

from coresim import Driver
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware.core import io
from firmware.core.bank import indicated_point
from firmware.design.banks import PAPER_U_NOM
from firmware.settings import DEFAULTS


def test_paper_rule_without_hysteresis() -> None:
    cfg = Driver().cfg
    thr = [int(round(r * PAPER_U_NOM * 100)) for r in (0.5, 0.8, 1.2)]
    assert list(cfg.thr[:3]) == thr
    for stw, want in ((0, 0), (thr[0], 0), (thr[0] + 1, 1), (thr[1], 1), (thr[1] + 1, 2), (thr[2], 2),
                      (thr[2] + 1, 3), (3000, 3)):
        for cur in range(4):
            assert indicated_point(cfg, cur, stw, 0) == want, (stw, cur)


def test_hysteresis_band() -> None:
    cfg = Driver().cfg
    h = cfg.hyst
    t = cfg.thr[1]
    assert indicated_point(cfg, 1, t + h, h) == 1
    assert indicated_point(cfg, 1, t + h + 1, h) == 2
    assert indicated_point(cfg, 2, t, h) == 2
    assert indicated_point(cfg, 2, t - h, h) == 1


def test_standby_picks_the_paper_controller_immediately() -> None:
    d = Driver()
    for stw, want in ((500, 0), (900, 1), (1300, 2), (1700, 3)):
        d.stw = stw
        assert d.tick().controller == want


def _engaged(stw: int) -> Driver:
    d = Driver()
    d.stw = stw
    d.run(2)
    d.tick(io.CMD_ENGAGE)
    return d


def test_dwell_time_before_a_switch() -> None:
    d = _engaged(1300)
    assert d.out.controller == 2
    n0 = d.out.switches
    d.stw = 1700
    dwell = d.cfg.dwell_ticks
    for _ in range(dwell - 1):
        assert d.tick().controller == 2
    assert d.tick().controller == 3
    assert d.out.switches == n0 + 1


def test_noisy_speed_log_does_not_chatter() -> None:
    d = _engaged(1020)  # at the 0.8 U_nom threshold
    rng = random.Random(3)
    n0 = d.out.switches
    for _ in range(3000):
        d.stw = 1020 + rng.randint(-30, 30)  # +-0.3 m/s noise, above the 0.2 m/s hysteresis
        d.tick()
    assert d.out.switches - n0 <= 2


def test_bumpless_transfer_at_switch() -> None:
    d = _engaged(1300)
    d.follow = True
    d.heading += 400  # an error to correct: the integrator and the derivative are busy
    d.run(200)
    before = d.out.rudder_order
    d.stw = 1700
    orders = []
    for _ in range(d.cfg.dwell_ticks + 3):
        orders.append(d.tick().rudder_order)
    assert d.out.controller == 3
    jumps = [abs(b - a) for a, b in zip([before] + orders, orders, strict=False)]
    assert max(jumps) <= 3  # 0.0003 rad: continuous


def test_switch_without_bumpless_would_jump() -> None:
    """The same switch with the integrator left alone jumps: the bumpless test above is not vacuous."""
    d = _engaged(1300)
    d.heading += 400
    d.run(200)
    cfg = d.cfg
    e = d.st.e_prev
    from firmware.core.fixed import mul_shift32

    p2 = mul_shift32(e, cfg.kp_m[2], cfg.kp_s[2])
    p3 = mul_shift32(e, cfg.kp_m[3], cfg.kp_s[3])
    assert abs(p2 - p3) >> io.FINE_SHIFT > 20


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 65535), st.integers(0, 1), st.integers(0, 65535),
                          st.integers(-32768, 32767), st.integers(0, io.CMD_COUNT - 1),
                          st.integers(-(2**31), 2**31 - 1)), min_size=1, max_size=80),
       st.integers(175, 6109))
def test_output_bounds_under_random_inputs(ticks: list[tuple[int, ...]], limit: int) -> None:
    d = Driver(settings=DEFAULTS.with_changes(rudder_limit=limit))
    d.follow = False
    d.tick(io.CMD_ENGAGE)
    for heading, fresh, stw, rudder, cmd, arg in ticks:
        d.heading = heading % io.HEADING_FULL
        d.send_heading = bool(fresh)
        d.stw = stw
        d.rudder = rudder
        out = d.tick(cmd, arg)
        lim = out.rudder_limit
        assert io.RUDDER_LIMIT_MIN <= lim <= d.cfg.rudder_max
        if out.mode in (io.MODE_AUTO, io.MODE_TURN):
            assert -lim <= out.rudder_order <= lim
        else:
            assert -d.cfg.rudder_max <= out.rudder_order <= d.cfg.rudder_max
        assert out.rudder_order_valid == (0 if out.mode == io.MODE_STANDBY else 1)
        assert 0 <= out.heading_to_steer < io.HEADING_FULL
        assert 0 <= out.setpoint < io.HEADING_FULL
        assert 0 <= out.controller < d.cfg.n_points
        assert 0 <= out.alarms < (1 << io.ALARM_COUNT)
        for name in io.State.__slots__:
            v = getattr(d.st, name)
            lo, hi = (-(2**63), 2**63 - 1) if name in ("integ", "wn", "we") else (-(2**31), 2**31 - 1)
            assert lo <= v <= hi, name
