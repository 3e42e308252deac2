"""The compiled plant step (`plant_emulator.compiled`) against the Python reference, bit for bit, step by
step: the state, the readings (values, times, failures), the gear, the engine and the sea's wind."""

from __future__ import annotations

import math

import pytest

from plant_emulator import compiled
from plant_emulator.container import ModelDomainError
from plant_emulator.plant import Plant, PlantConfig


def _events(p: Plant, k: int) -> dict[str, float]:
    """A timeline of orders and failures on step k; returns the step's extra orders."""
    if k == 300:
        p.inject("gyro", "spike", magnitude=0.1, count=3)
    elif k == 450:
        p.inject("log", "spike", magnitude={"stw": 0.5}, count=2)
    elif k == 600:
        p.inject("gear", "slow", value=0.5)
    elif k == 900:
        p.inject("gnss", "freeze")
    elif k == 1100:
        p.clear("gnss")
        p.inject("gear", "stuck")
    elif k == 1250:
        p.clear("gear", "stuck")
        p.inject("rudder", "nan")
    elif k == 1400:
        p.clear("rudder")
        p.inject("gear", "offset", value=0.01)
        p.inject("gyro", "dropout")
    elif k == 1500:
        p.clear("gyro")
        return {"stw_order": 6.0}
    elif k == 2200:
        return {"speed_order": 7.5}
    elif k == 2600:
        return {"rpm_order": 90.0}
    return {}


def _run(kernel: str, n: int, read_every: int = 1, **cfg: object) -> list[str]:
    p = Plant(PlantConfig(kernel=kernel, **cfg))  # type: ignore[arg-type]
    assert p.kernel == kernel
    out = [repr([(r.kind, r.t, r.values) for r in p.sensor_readings()])]
    for k in range(n):
        order = math.radians(8.0 * math.sin(k / 150.0)) if k % 3 else None
        s = p.step(order, **_events(p, k))
        row: list[object] = [tuple(s), p.gear.angle, p.gear.order, p.engine.rpm_order, p.engine.stw_order,
                             p.sea.wind_speed, p.sea.wave_moment, p.t, s.sog, s.cog]
        if k % read_every == 0:
            row.append([(r.kind, r.t, r.values) for r in p.sensor_readings()])
            row.append(p.sensor_readings())  # a second call at the same time: nothing due
        out.append(repr(row))
    return out


CASES = {
    "calm": {"sea": 0},
    "rough+current": {"sea": "rough", "current_drift": 1.0, "current_set": 2.0, "seed": 1},
    "sea 6, wind from the beam": {"sea": 6, "wind_from": 1.5, "seed": 7},
    "paper plant, sea 5": {"model": "paper", "sea": 5, "current_drift": 0.5, "seed": 3},
    "ideal sensors, sea 4": {"sea": 4, "ideal_sensors": True, "seed": 2},
    "explicit wind, h 0.05": {"sea": 3, "wind_speed": 20.0, "h": 0.05, "seed": 4},
    "sea 6, head seas": {"sea": 6, "wind_from": 0.0, "heading": 0.0, "seed": 8},
    "sea 5, following seas (encounter held at 0.3)": {"sea": 5, "wind_from": math.pi, "heading": 0.0,
                                                     "seed": 9},
    "old wave model, sea 6": {"sea": 6, "wave_model": "gauss-markov", "seed": 7},
    "paper plant, old wave model": {"model": "paper", "sea": 4, "wave_model": "gauss-markov", "seed": 3},
    # the wave moment through the paper plant's inertia at its present speed (`nomoto.yaw_inertia`)
    "paper plant, sea 4, harbour speed": {"model": "paper", "sea": 4, "speed": 5.1, "wind_from": 1.0,
                                          "seed": 5},
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_equals_the_reference(case: str) -> None:
    cfg = CASES[case]
    ref = _run("python", 3000, **cfg)
    got = _run("compiled", 3000, **cfg)
    bad = [i for i, (a, b) in enumerate(zip(ref, got, strict=True)) if a != b]
    assert not bad, f"first mismatch at step {bad[0]}:\n{ref[bad[0]]}\n{got[bad[0]]}"


def test_readings_skipped_on_some_steps_draw_nothing() -> None:
    """A plant stepped several times per tick (task period 0.3 s) reads its sensors once per tick: the steps
    whose readings nobody takes draw no noise, as in the reference."""
    cfg = {"sea": "rough", "seed": 5}
    assert _run("python", 2500, read_every=3, **cfg) == _run("compiled", 2500, read_every=3, **cfg)


def test_noise_buffers_refill_across_many_blocks() -> None:
    """Long enough for the sea's and the sensors' buffers to refill (65 k sea, 64 k sensor normals)."""
    def last(kernel: str) -> tuple[object, ...]:
        p = Plant(PlantConfig(kernel=kernel, sea=7, seed=11))
        readings = []
        for _ in range(40_000):
            p.step(0.05)
            readings = p.sensor_readings()
        return tuple(p.state), repr(readings), p.sea.wind_speed
    assert last("python") == last("compiled")


def test_domain_error_message_is_the_reference_s() -> None:
    msgs = []
    for kernel in compiled.KERNELS:
        p = Plant(PlantConfig(kernel=kernel))
        p.step(0.1)
        p.ship.state[7] = math.radians(61.0)  # rolled past the model's domain
        with pytest.raises(ModelDomainError) as e:
            p.step(0.1)
        msgs.append(str(e.value))
    assert msgs[0] == msgs[1] and "capsized" in msgs[0]


def test_kernel_choice_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(compiled.KERNEL_ENV, "python")
    assert Plant(PlantConfig()).kernel == "python"
    assert Plant(PlantConfig(kernel="compiled")).kernel == "compiled"
    monkeypatch.delenv(compiled.KERNEL_ENV)
    assert Plant(PlantConfig()).kernel == "compiled"
    with pytest.raises(ValueError, match="plant kernel"):
        Plant(PlantConfig(kernel="fortran"))


def test_orders_and_failures_reach_the_kernel_through_the_objects() -> None:
    """The gear, engine and sea objects keep their API: their attributes are the kernel's values."""
    p = Plant(PlantConfig(kernel="compiled", sea=4, seed=1))
    p.gear.set_order(math.radians(5.0))
    p.step(None)
    assert p.state.rudder_order == pytest.approx(math.radians(5.0)) and p.gear.angle > 0.0
    p.gear.fail("stuck")
    a = p.gear.angle
    p.step(math.radians(-5.0))
    assert p.gear.stuck and p.gear.angle == a
    p.step(None, stw_order=6.0)
    assert p.engine.stw_order == 6.0 and p.state.rpm_order == p.engine.rpm_order
    p.step(None, rpm_order=80.0)
    assert p.engine.stw_order is None and p.engine.rpm_order == 80.0
    assert p.sea.wind_speed > 0.0 and p.ship.state[0] == p.state.u
