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


@pytest.mark.parametrize("kernel", ["compiled", "python"])
def test_the_wind_instrument_reads_the_apparent_wind_and_changes_no_other_reading(kernel):
    """`PlantConfig.wind_instrument`: 130306's apparent wind at 10 Hz from the sea's present wind (gusts
    included) and the ship's motion; its own random stream, so the four other sensors read as without it."""
    cfg = dict(model="container", sea=4, speed=5.6, heading=math.radians(90.0), seed=3, kernel=kernel)
    with_w, without = Plant(PlantConfig(wind_instrument=True, **cfg)), Plant(PlantConfig(**cfg))
    assert "wind" in with_w.sensors and "wind" not in without.sensors
    speeds, angles, truth = [], [], []
    for _ in range(600):
        with_w.step(0.0, stw_order=5.6)
        without.step(0.0, stw_order=5.6)
        a = with_w.sensor_readings()
        b = without.sensor_readings()
        assert [r for r in a if r.kind != "wind"] == b
        for r in a:
            if r.kind == "wind":
                speeds.append(r.values["speed"])
                angles.append(r.values["angle"])
                truth.append(with_w.wind_instrument.apparent(with_w.state))
    assert len(speeds) == 600  # 10 Hz
    v, g = np.array(truth).T
    # the wind from North on a ship heading East at 5.6 m/s: from the port bow, faster than the wind
    assert -math.pi / 2 < float(np.mean(g)) < 0.0 and float(np.mean(v)) > 9.4
    assert float(np.std(v)) > 0.5  # the gusts
    err = np.array(speeds) - v
    assert 0.15 < float(np.std(err)) < 0.35  # the instrument's 0.25 m/s
    da = (np.array(angles) - g + math.pi) % (2 * math.pi) - math.pi
    assert math.radians(1.0) < float(np.std(da)) < math.radians(2.0)
