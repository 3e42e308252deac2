import math

import pytest

from plant_emulator import nomoto
from plant_emulator.nomoto import NomotoShip, nomoto_parameters, table1


def test_table1_converted_to_starboard_positive_with_the_k3_typo_fixed():
    pts = table1()
    assert [p.speed_ratio for p in pts] == [0.5, 0.8, 1.2, 1.5]
    assert [p.K for p in pts] == [0.0129, 0.0254, 0.0553, 0.1046]
    assert [p.T for p in pts] == [6.6299, 12.1056, 20.7414, 33.2830]
    assert pts[2].speed == pytest.approx(1.2 * 12.75)
    assert nomoto.K3_PRINTED == -0.553
    # the paper's own gains for point 3 (beta = 40) need K = -0.0553 in its sign: Ki = 1/(3 beta^2 K)
    assert 1 / (3 * 40**2 * -0.0553) == pytest.approx(-0.0038, abs=5e-5)


def test_interpolation_in_speed():
    assert nomoto_parameters(0.5 * 12.75) == pytest.approx((0.0129, 6.6299))
    k, t = nomoto_parameters(12.75)  # halfway between 0.8 and 1.2
    assert k == pytest.approx((0.0254 + 0.0553) / 2) and t == pytest.approx((12.1056 + 20.7414) / 2)
    assert nomoto_parameters(1.0) == nomoto_parameters(0.5 * 12.75)  # held below the table
    assert nomoto_parameters(30.0) == nomoto_parameters(1.5 * 12.75)


def test_first_order_response_positive_rudder_to_starboard():
    ship = NomotoShip(speed=12.75, gear="paper")
    d = math.radians(2.0)
    for _ in range(3000):
        ship.step(0.1, d)
    k, _ = nomoto_parameters(12.75)
    assert ship.r == pytest.approx(k * d, rel=1e-6)
    assert ship.state[5] > 0 and ship.state[4] > 0


def test_mirror_and_speed_lag():
    a, b = NomotoShip(speed=8.0), NomotoShip(speed=8.0)
    for _ in range(2000):
        a.step(0.1, 0.2, rpm_order=100.0)
        b.step(0.1, -0.2, rpm_order=100.0)
    assert a.state[5] == pytest.approx(-b.state[5], rel=1e-12)
    assert a.state[4] == pytest.approx(-b.state[4], rel=1e-12)
    expected = 12.75 + (8.0 - 12.75) * math.exp(-200.0 / nomoto.SPEED_TIME_CONSTANT)
    assert a.u == pytest.approx(expected, rel=1e-9)


def test_paper_plant_in_a_rough_sea_reports_the_true_rudder():
    from plant_emulator.plant import Plant, PlantConfig

    plant = Plant(PlantConfig(model="paper", sea="rough", seed=1))
    for _ in range(600):
        st = plant.step(0.0)
    assert st.rudder == 0.0 and plant.ship.state[8] == 0.0
    assert abs(st.rot) > 0  # the waves make it yaw
