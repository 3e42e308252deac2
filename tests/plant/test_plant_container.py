import math

import numpy as np
import pytest

from plant_emulator import container as c
from plant_emulator import reference
from plant_emulator.plant import Plant, PlantConfig


def test_straight_running_stays_straight_for_an_hour():
    plant = Plant(PlantConfig(model="container", speed=7.0, heading=0.3, ideal_sensors=True))
    psi0 = float(plant.ship.state[5])
    for _ in range(36000):  # one simulated hour at h = 0.1 s
        plant.step(0.0)
    assert plant.t == pytest.approx(3600.0)
    assert abs(float(plant.ship.state[5]) - psi0) < 1e-6
    assert abs(plant.ship.v) < 1e-9 and abs(plant.ship.r) < 1e-9
    assert plant.state.u == pytest.approx(7.0, rel=1e-9)  # steady: the rpm holds the speed
    assert plant.state.north == pytest.approx(7.0 * 3600.0 * math.cos(0.3), rel=1e-9)


def test_kernel_matches_a_straight_transcription_of_container_m():

    rpm = c.rpm_for_speed(7.0)
    order = math.radians(5.0)
    x = [7.0, 0, 0, 0, 0, 0, 0, 0, 0, rpm]
    ship = c.ContainerShip(7.0)
    for _ in range(3000):
        x = reference.rk4(reference.container, x, [order, 70.0], 0.1)
        ship.step(0.1, order, 70.0)
    s = ship.state
    # the gear is advanced exactly here and by RK4 there: agreement to a few parts in 1e4
    assert s[5] == pytest.approx(x[5], rel=2e-4)
    assert s[2] == pytest.approx(x[2], rel=2e-4)
    assert s[0] == pytest.approx(x[0], rel=1e-5)
    assert s[9] == pytest.approx(x[9], rel=1e-6)
    assert s[3] == pytest.approx(x[3], abs=0.5) and s[4] == pytest.approx(x[4], abs=0.5)


def test_derivatives_equal_the_transcription_at_a_random_state():

    rng = np.random.default_rng(5)
    for _ in range(20):
        u, v, r, p, phi = (
            6 + rng.random(),
            rng.normal(0, 0.3),
            rng.normal(0, 0.005),
            rng.normal(0, 0.003),
            rng.normal(0, 0.05),
        )
        psi, delta, n = rng.random() * 6, rng.normal(0, 0.1), 50 + 30 * rng.random()
        ref = reference.container([u, v, r, 0, 0, psi, p, phi, delta, n], [delta, n])
        got = c.derivatives(u, v, r, psi, p, phi, delta, n, n / 60.0, 0.0, 0.0, 0.0, 0.0)
        np.testing.assert_allclose(got, [ref[i] for i in (0, 1, 2, 3, 4, 5, 6, 7, 9)], rtol=1e-10, atol=1e-12)


def test_port_and_starboard_turns_mirror_each_other():
    stbd, port = c.ContainerShip(7.0), c.ContainerShip(7.0)
    for k in range(6000):
        a = math.radians(10.0 if k < 3000 else -4.0)
        stbd.step(0.1, a)
        port.step(0.1, -a)
    s, p = stbd.state, port.state
    mirror = np.array([1, -1, -1, 1, -1, -1, -1, -1, -1, 1])
    np.testing.assert_allclose(p, mirror * s, rtol=1e-9, atol=1e-9)
    assert s[2] < 0 and s[5] > 0  # turned to starboard, now swinging back under port rudder


def test_positive_rudder_turns_to_starboard():
    ship = c.ContainerShip(7.0)
    for _ in range(600):
        ship.step(0.1, math.radians(5))
    assert ship.r > 0 and ship.state[5] > 0 and ship.state[4] > 0  # yaw rate +, heading +, moved east
    assert ship.state[7] < 0  # heels outward (to port) in a starboard turn


def test_cannot_start_from_rest_and_rejects_bad_steps():
    with pytest.raises(ValueError, match="rest"):
        c.ContainerShip(speed=0.0)
    ship = c.ContainerShip(7.0)
    for bad in (0.0, -0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt"):
            ship.step(bad, 0.0)


def test_steady_speed_and_rpm_invert_each_other():
    for rpm in (20.0, 45.5, 70.0, 110.0, 160.0):
        speed = c.steady_speed(rpm)
        assert c.rpm_for_speed(speed) == pytest.approx(rpm, rel=1e-10)
        assert abs(c.surge_acceleration(speed, rpm)) < 1e-12
    table = c.speed_table()
    for speed in (2.0, 3.5, 7.0, 9.99, 11.5):
        rpm = table.rpm(speed)
        assert table.speed(rpm) == pytest.approx(speed, rel=1e-12)
        assert c.steady_speed(rpm) == pytest.approx(speed, rel=1e-9)  # the table is the model's own


def test_speed_order_reaches_that_speed():
    plant = Plant(PlantConfig(model="container", speed=7.0, h=0.5, ideal_sensors=True))
    plant.step(0.0, speed_order=9.0)
    assert plant.engine.rpm_order == pytest.approx(c.rpm_for_speed(9.0), rel=1e-6)
    for _ in range(6000):  # 3000 s
        plant.step()
    assert plant.state.stw == pytest.approx(9.0, rel=2e-3)
    assert plant.state.rpm == pytest.approx(plant.engine.rpm_order, rel=1e-6)


def test_hard_over_at_full_speed_capsizes_with_a_clear_error():
    # The Son & Nomoto ship (GM = 0.3 m) heels over at 160 rpm (16.8 m/s) with 35 deg of rudder: the
    # coupled steering and rolling of the original paper. The plant stops at 60 deg of roll.
    ship = c.ContainerShip(rpm=160, gear="paper")
    with pytest.raises(c.ModelDomainError, match="capsized"):
        for _ in range(1000):
            ship.step(0.1, math.radians(35))
    assert abs(ship.state[7]) >= c.MAX_ROLL and np.isfinite(ship.state).all()
    ship = c.ContainerShip(rpm=100, gear="paper")  # 10.5 m/s: heels (up to about 19 deg), survives
    for _ in range(3000):
        ship.step(0.1, math.radians(35))
    assert math.radians(1) < abs(ship.state[7]) < math.radians(25)
