import math

import numpy as np
import pytest

from plant_emulator.plant import Plant, PlantConfig
from plant_emulator.sea import PRESETS, Sea


def _series(seed, n=2000):
    sea = Sea("rough", seed=seed, wind_from=0.5)
    return np.array(
        [[getattr(sea.loads(0.1, 7.0, 0.0, 0.0), k) for k in ("fx", "fy", "fk", "fn")] for _ in range(n)]
    )


def test_reproducible_with_a_seed():
    np.testing.assert_array_equal(_series(7), _series(7))
    assert not np.array_equal(_series(7), _series(8))


def test_calm_has_no_loads_and_presets_grow():
    calm = Sea("calm")
    loads = calm.loads(0.1, 7.0, 0.0, 0.0)
    assert (loads.fx, loads.fy, loads.fk, loads.fn) == (0.0, 0.0, 0.0, 0.0)
    assert PRESETS["calm"].wind_speed < PRESETS["moderate"].wind_speed < PRESETS["rough"].wind_speed
    assert PRESETS["moderate"].wave_yaw_std < PRESETS["rough"].wave_yaw_std
    with pytest.raises(ValueError):
        Sea("hurricane")


def test_wave_yaw_moment_statistics():
    sea = Sea("rough", seed=3, wave_model="gauss-markov")
    sea.state = type(sea.state)("waves", 0.0, 0.0, 20.0, PRESETS["rough"].wave_yaw_std, 10.0)
    sea.wave.std = PRESETS["rough"].wave_yaw_std
    x = np.array([sea.loads(0.5, 7.0, 0.0, 0.0).fn for _ in range(40000)])
    assert x.std() == pytest.approx(PRESETS["rough"].wave_yaw_std, rel=0.1)
    lag = int(10.0 / 0.5)  # correlation at one time constant is 1/e
    rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1), abs=0.08)


def test_head_wind_slows_and_beam_wind_pushes_to_leeward():
    head = Sea("rough", wind_from=0.0, seed=1)
    loads = head.loads(0.1, 7.0, 0.0, 0.0)
    assert loads.fx < 0 and abs(loads.fy) < 1e-6 * abs(loads.fx)
    beam = Sea("rough", wind_from=math.pi / 2, seed=1)  # from the east, ship heading north
    loads = beam.loads(0.1, 7.0, 0.0, 0.0)
    assert loads.fy < 0 and loads.fk < 0  # pushed to port, heeled to port


def test_current_acts_on_position_and_ground_speed_not_on_speed_through_water():
    base = dict(model="container", speed=7.0, ideal_sensors=True)
    still = Plant(PlantConfig(**base))
    drift = Plant(PlantConfig(**base, current_set=math.pi / 2, current_drift=1.0))
    for _ in range(1000):
        still.step(0.0)
        drift.step(0.0)
    assert drift.state.stw == pytest.approx(still.state.stw, rel=1e-12)
    assert drift.state.east == pytest.approx(100.0, rel=1e-9)
    assert drift.state.north == pytest.approx(still.state.north, rel=1e-12)
    assert drift.state.sog == pytest.approx(math.hypot(7.0, 1.0), rel=1e-9)
    assert drift.state.cog == pytest.approx(math.atan2(1.0, 7.0), rel=1e-9)


def test_rough_sea_makes_the_ship_yaw():
    plant = Plant(PlantConfig(model="container", sea="rough", seed=2, wind_from=1.0))
    headings = []
    for _ in range(3000):
        headings.append(plant.step(0.0).heading)
    assert np.ptp(headings) > math.radians(0.5)


def test_whole_plant_is_reproducible_step_for_step():
    def run(seed):
        plant = Plant(
            PlantConfig(model="container", sea="moderate", seed=seed, current_drift=0.5, wind_from=2.0)
        )
        out = []
        for k in range(1500):
            plant.step(math.radians(3.0 if (k // 300) % 2 else -3.0))
            out += [(r.kind, r.t, tuple(r.values.values())) for r in plant.sensor_readings()]
        return plant.state.as_dict(), out

    a, b, c = run(11), run(11), run(12)
    assert a == b
    assert a != c
