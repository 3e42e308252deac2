import math

import pytest

from plant_emulator.plant import Plant, PlantConfig


@pytest.mark.parametrize("model", ["container", "paper"])
@pytest.mark.parametrize(
    "field,kwargs",
    [
        ("rudder_order", {"rudder_order": math.nan}),
        ("rudder_order", {"rudder_order": math.inf}),
        ("rpm_order", {"rpm_order": math.nan}),
        ("rpm_order", {"rpm_order": -math.inf}),
        ("speed_order", {"speed_order": math.nan}),
        ("speed_order", {"speed_order": math.inf}),
    ],
)
def test_nan_or_infinite_orders_raise_naming_the_field_and_are_not_integrated(model, field, kwargs):
    plant = Plant(PlantConfig(model=model))
    plant.step(0.01)
    before = plant.ship.state.copy()
    t = plant.t
    with pytest.raises(ValueError, match=field):
        plant.step(**kwargs)
    assert plant.t == t
    assert (plant.ship.state == before).all()


def test_none_keeps_the_last_order_and_out_of_range_orders_are_rejected():
    plant = Plant(PlantConfig(model="container", steering="paper"))
    plant.step(math.radians(20))
    for _ in range(100):
        plant.step(None)
    assert plant.state.rudder_order == pytest.approx(math.radians(20))
    assert plant.state.rudder == pytest.approx(math.radians(20))
    with pytest.raises(ValueError, match="rpm_order"):
        plant.step(rpm_order=200.0)
    with pytest.raises(ValueError, match="speed_order"):
        plant.step(speed_order=30.0)
    with pytest.raises(ValueError, match="not both"):
        plant.step(rpm_order=60.0, speed_order=6.0)


def test_config_is_validated():
    with pytest.raises(ValueError, match="h"):
        Plant(PlantConfig(h=0.0))
    with pytest.raises(ValueError, match="model"):
        Plant(PlantConfig(model="tanker"))
    with pytest.raises(ValueError, match="profile"):
        Plant(PlantConfig(steering="hydraulic"))
    with pytest.raises(ValueError, match="unknown plant setting"):
        Plant(colour="red")


def test_state_is_si_and_complete():
    plant = Plant(PlantConfig(model="container", heading=math.radians(350)))
    st = plant.step(math.radians(-5))
    d = st.as_dict()
    assert {"t", "heading", "rot", "lat", "lon", "stw", "sog", "cog", "rudder", "rpm"} <= set(d)
    assert 0 <= st.heading < 2 * math.pi and st.t == pytest.approx(0.1)
    for _ in range(1000):
        st = plant.step()
    assert st.heading < math.radians(350) and st.rot < 0


def test_a_bad_order_leaves_the_other_orders_untouched():
    plant = Plant(PlantConfig(model="container"))
    plant.step(0.02, rpm_order=60.0)
    with pytest.raises(ValueError, match="rpm_order"):
        plant.step(0.08, rpm_order=math.nan)
    with pytest.raises(ValueError, match="speed_order"):
        plant.step(-0.08, speed_order=math.inf)
    assert plant.gear.order == pytest.approx(0.02) and plant.engine.rpm_order == 60.0
