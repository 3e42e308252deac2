import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant_emulator.steering_gear import PROFILES, SteeringGear, advance

orders = st.lists(
    st.tuples(st.floats(-1.5, 1.5, allow_nan=False), st.integers(1, 80)), min_size=1, max_size=25
)


@settings(max_examples=60, deadline=None)
@given(profile=st.sampled_from(sorted(PROFILES)), sequence=orders, h=st.sampled_from([0.05, 0.1, 0.5]))
def test_gear_never_exceeds_its_angle_or_rate_limit(profile, sequence, h):
    gear = SteeringGear(profile)
    p = gear.profile
    prev = gear.angle
    for order, steps in sequence:
        gear.set_order(order)
        assert abs(gear.order) <= p.max_angle
        for _ in range(steps):
            angle = gear.step(h)
            assert abs(angle) <= p.max_angle + 1e-15
            assert abs(angle - prev) <= p.max_rate * h * (1 + 1e-12)
            prev = angle


def test_paper_profile_meets_solas_35_to_30_in_28_s():
    gear = SteeringGear("paper", angle=math.radians(35))
    gear.set_order(math.radians(-30))
    t = 0.0
    while gear.angle > math.radians(-30) + 1e-12:
        gear.step(0.1)
        t += 0.1
    assert t <= 28.0
    assert t == pytest.approx(65 / 2.5, abs=0.11)


def test_mss_profile_is_a_rate_limited_one_second_lag():
    gear = SteeringGear("mss")
    gear.set_order(math.radians(20))  # limited to 10 deg
    assert gear.order == pytest.approx(math.radians(10))
    gear.step(1.0)
    assert gear.angle == pytest.approx(math.radians(5))  # 5 deg/s while saturated
    # below 5 deg of error the lag takes over: error decays as exp(-t/1s)
    angle = advance(0.0, 0.01, 2.0, math.radians(5), 1.0)
    assert 0.01 - angle == pytest.approx(0.01 * math.exp(-2.0), rel=1e-12)


def test_failures_stuck_slow_offset():
    gear = SteeringGear("paper")
    gear.set_order(math.radians(10))
    gear.step(1.0)
    a = gear.angle
    gear.fail("stuck")
    for _ in range(10):
        gear.step(0.1)
    assert gear.angle == a
    gear.clear("stuck")
    gear.fail("slow", 0.5)
    gear.step(1.0)
    assert gear.angle - a == pytest.approx(math.radians(1.25))
    gear.fail("offset", math.radians(2))
    assert gear.sensor_angle() == pytest.approx(gear.angle + math.radians(2))
    gear.clear()
    assert gear.sensor_angle() == gear.angle and gear.rate == gear.profile.max_rate
    with pytest.raises(ValueError):
        gear.fail("broken")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "x"])
def test_nan_orders_raise_value_error_naming_the_field(bad):
    gear = SteeringGear("mss")
    with pytest.raises(ValueError, match="rudder_order"):
        gear.set_order(bad)
    assert gear.order == 0.0
