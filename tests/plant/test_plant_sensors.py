import math

import numpy as np
import pytest

from plant_emulator.plant import Plant, PlantConfig


def _run(plant, seconds):
    got = {"gyro": [], "log": [], "gnss": [], "rudder": []}
    got_first = plant.sensor_readings()
    for r in got_first:
        got[r.kind].append(r)
    for _ in range(int(round(seconds / plant.h))):
        plant.step(math.radians(3))
        for r in plant.sensor_readings():
            got[r.kind].append(r)
    return got


def test_each_sensor_has_its_rate():
    got = _run(Plant(PlantConfig(seed=1)), 10.0)
    assert len(got["gyro"]) == 101 and len(got["rudder"]) == 101
    assert len(got["log"]) == 11 and len(got["gnss"]) == 11
    ts = [r.t for r in got["gyro"]]
    assert np.allclose(np.diff(ts), 0.1)
    assert set(got["gnss"][0].values) == {"lat", "lon", "cog", "sog"}
    assert set(got["gyro"][0].values) == {"heading", "rot"}


def test_ideal_sensors_read_the_truth_and_real_ones_are_noisy_and_quantised():
    ideal = Plant(PlantConfig(ideal_sensors=True, seed=1))
    ideal.step(0.01)
    readings = {r.kind: r for r in ideal.sensor_readings()}
    assert readings["gyro"].values["heading"] == ideal.state.heading
    assert readings["rudder"].values["angle"] == ideal.state.rudder
    real = Plant(PlantConfig(seed=1))
    hs = []
    for _ in range(200):
        real.step(0.0)
        hs += [r.values["heading"] for r in real.sensor_readings() if r.kind == "gyro"]
    hs = np.degrees(np.array(hs))
    hs = (hs + 180) % 360 - 180
    assert 0.02 < hs.std() < 0.1
    assert np.allclose(np.round(hs / 0.01) * 0.01, hs, atol=1e-9)


def test_failures_dropout_freeze_spike_nan_and_clear():
    plant = Plant(PlantConfig(seed=4, ideal_sensors=True))
    plant.inject("log", "dropout")
    got = _run(plant, 3.0)
    assert got["log"] == [] and len(got["gyro"]) == 31
    plant.clear("log")
    plant.inject("gyro", "freeze")
    got = _run(plant, 3.0)
    assert len({r.values["heading"] for r in got["gyro"]}) == 1
    plant.clear("gyro")
    plant.inject("rudder", "spike", magnitude=0.3, count=2)
    got = _run(plant, 1.0)
    spikes = [r.values["angle"] - plant.gear.angle for r in got["rudder"]]
    assert sum(1 for s in spikes if s > 0.25) == 2 and plant.sensors["rudder"].failure is None
    plant.inject("gnss", "nan")
    got = _run(plant, 2.0)
    assert got["gnss"] and all(math.isnan(v) for r in got["gnss"] for v in r.values.values())
    plant.inject("gear", "offset", value=0.02)
    plant.clear("gnss")
    got = _run(plant, 0.5)
    assert got["rudder"][-1].values["angle"] == pytest.approx(plant.gear.angle + 0.02)
    with pytest.raises(ValueError):
        plant.inject("radar", "nan")
