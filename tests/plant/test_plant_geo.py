import math

import pytest
from geographiclib.geodesic import Geodesic

from plant_emulator import geo
from plant_emulator.plant import Plant, PlantConfig


@pytest.mark.parametrize("lat0", [35.71, 0.0, 60.0])
def test_100_km_due_north_matches_wgs84_within_1_m(lat0):
    plant = Plant(
        PlantConfig(
            model="container", speed=10.0, h=1.0, lat=lat0, lon=-0.64, heading=0.0, ideal_sensors=True
        )
    )
    while plant.state.north < 100_000.0:
        plant.step(0.0)
    north = plant.state.north
    assert abs(plant.state.east) < 1e-9
    ref = Geodesic.WGS84.Direct(lat0, -0.64, 0.0, north)
    m_per_deg_lat, _ = geo.metres_per_degree(lat0 + 0.45)
    assert abs(plant.state.lat - ref["lat2"]) * m_per_deg_lat < 1.0
    assert plant.state.lon == pytest.approx(-0.64, abs=1e-12)
    # and the geodesic distance back to the start is the distance run
    assert geo.distance(lat0, -0.64, plant.state.lat, plant.state.lon) == pytest.approx(north, abs=1.0)


def test_small_steps_east_follow_the_parallel():
    lat, lon = math.radians(45.0), 0.0
    for _ in range(1000):  # 10 km east in 10 m steps
        lat, lon = geo.advance(lat, lon, 0.0, 10.0)
    _, n = geo.radii(math.radians(45.0))
    assert math.degrees(lat) == pytest.approx(45.0, abs=1e-12)
    assert lon * n * math.cos(math.radians(45.0)) == pytest.approx(10_000.0, rel=1e-9)
    # a short eastward hop agrees with the geodesic to well under a metre
    d = geo.distance(45.0, 0.0, math.degrees(lat), math.degrees(lon))
    assert d == pytest.approx(10_000.0, abs=0.5)


def test_wgs84_constants_come_from_geographiclib():
    assert geo.A == 6378137.0
    assert geo.F == pytest.approx(1 / 298.257223563)
    m, n = geo.radii(0.0)
    assert n == pytest.approx(6378137.0) and m == pytest.approx(6335439.327, abs=1e-3)
