"""The composite plant: ship (container or paper Nomoto) + steering gear + engine + sea + sensors + WGS-84.

Pure physics: no I/O, no bus, no clock. ``plant_emulator/node.py`` puts it on the bus.

    plant = Plant(PlantConfig(model="container", sea=4, seed=1))
    state = plant.step(math.radians(5))          # rudder order (rad, + = starboard), or None to keep it
    for reading in plant.sensor_readings():      # Reading(kind, t, values) due at plant.t
        ...

Failures are injected through the sensor and gear objects (``plant.sensors["gyro"].fail("freeze")``,
``plant.gear.fail("stuck")``) or ``plant.inject(target, mode, ...)``; never by editing the state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from . import compiled
from .container import ContainerShip, ModelDomainError
from .nomoto import U_NOM, NomotoShip
from .sea import Sea, SeaState
from .sensors import Reading, Sensor, WindInstrument, default_suite
from .steering_gear import GearProfile, check_finite

MODELS = ("container", "paper")
DEFAULT_SPEED = {"container": 7.0, "paper": U_NOM}
DEFAULT_STEERING = {"container": "mss", "paper": "paper"}
TWO_PI = 2.0 * math.pi
_DEG = 180.0 / math.pi


@dataclass
class PlantConfig:
    model: str = "container"  # "container" (Son & Nomoto) | "paper" (Table 1 Nomoto)
    h: float = 0.1  # s, fixed step
    steering: str | GearProfile | None = None  # "mss" | "paper" | GearProfile; default per model
    speed: float | None = None  # m/s, initial steady speed (default 7.0 container, 12.75 paper)
    rpm: float | None = None  # or the initial shaft speed (rpm), overrides speed
    heading: float = 0.0  # rad, true
    lat: float = 35.71  # deg (Oran roads)
    lon: float = -0.64  # deg
    sea: int | str | SeaState = 0  # WMO sea state 0..9, or its name (`plant_emulator.sea.SEA_STATES`)
    wind_speed: float | None = None  # m/s, mean wind instead of the sea state's (its waves stay)
    wind_from: float = 0.0  # rad, true, where the wind blows from
    current_set: float = 0.0  # rad, true, where the current flows to
    current_drift: float = 0.0  # m/s
    seed: int = 0
    ideal_sensors: bool = False
    # the wave yaw: "resonator" (narrow-band at the encounter frequency, issue 12) | "gauss-markov" (the old
    # broadband moment: reproduces old run folders); `plant_emulator.sea.WAVE_MODELS`
    wave_model: str = "resonator"
    # "compiled" (one numba call per step: `plant_emulator.compiled`) | "python" (the reference objects);
    # None: $STAND_PLANT_KERNEL, else compiled. Both give the same floats, bit for bit.
    kernel: str | None = None
    # a masthead wind instrument (130306 apparent wind, `sensors.WindInstrument`): off by default, so that
    # the run folders of the shipped scenarios stay as they were; `stand trials` turns it on
    wind_instrument: bool = False


_FIELDS = (
    "t",
    "heading",
    "rot",
    "roll",
    "u",
    "v",
    "stw",
    "sog",
    "cog",
    "lat",
    "lon",
    "north",
    "east",
    "rudder",
    "rudder_sensor",
    "rudder_order",
    "rpm",
    "rpm_order",
)


class PlantState(tuple):  # type: ignore[type-arg]
    """The plant's state after a step, SI units (immutable; fields computed from the raw values on access).

    t (s); heading (rad, true, 0..2pi); rot (rad/s, + = to starboard); roll (rad, + = starboard down);
    u, v (m/s through water); stw (m/s, what a log reads: u); sog (m/s) and cog (rad, true, 0..2pi) over
    ground; lat, lon (deg, WGS-84); north, east (m from the start); rudder (rad, actual), rudder_sensor (rad,
    incl. the sensor's offset failure), rudder_order (rad, as limited by the gear); rpm, rpm_order.
    Raw layout: the ship's 10 states [u v r x y psi p phi delta n], then lat, lon (rad), t, rudder sensor,
    rudder order, rpm order, current north, current east.
    """

    __slots__ = ()

    lat = property(lambda self: self[10] * _DEG)
    lon = property(lambda self: self[11] * _DEG)
    t = property(lambda self: self[12])
    rudder = property(lambda self: self[8])
    rudder_sensor = property(lambda self: self[13])
    rudder_order = property(lambda self: self[14])
    rpm_order = property(lambda self: self[15])
    heading = property(lambda self: self[5] % TWO_PI)
    rot = property(lambda self: self[2] * math.cos(self[7]))
    roll = property(lambda self: self[7])
    u = property(lambda self: self[0])
    v = property(lambda self: self[1])
    stw = property(lambda self: self[0])
    north = property(lambda self: self[3])
    east = property(lambda self: self[4])
    rpm = property(lambda self: self[9])

    def _ground(self) -> tuple[float, float]:
        u, v, psi, phi = self[0], self[1], self[5], self[7]
        c, sn = math.cos(psi), math.sin(psi)
        cphi = math.cos(phi)
        return u * c - v * sn * cphi + self[16], u * sn + v * c * cphi + self[17]

    @property
    def sog(self) -> float:
        return math.hypot(*self._ground())

    @property
    def cog(self) -> float:
        vn, ve = self._ground()
        return math.atan2(ve, vn) % TWO_PI

    def as_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in _FIELDS}

    def __repr__(self) -> str:
        return "PlantState(" + ", ".join(f"{k}={v!r}" for k, v in self.as_dict().items()) + ")"


def _yaw_inertia(model: str) -> float | str | None:
    """The ship's effective yaw inertia for the wave moment: the container ship's from its length (None:
    `plant_emulator.sea.YAW_INERTIA_175` scaled); the paper plant's from its Nomoto model at the present
    speed (``"nomoto"``: `plant_emulator.nomoto.yaw_inertia`; the moment enters as an equivalent rudder
    fn / (c u^2), r' = K delta / T: I = c u^2 T / K, which Table 1 makes change with speed)."""
    return None if model == "container" else "nomoto"


class Plant:
    def __init__(self, config: PlantConfig | None = None, **overrides: Any) -> None:
        cfg = config or PlantConfig()
        for k, v in overrides.items():
            if not hasattr(cfg, k):
                raise ValueError(f"unknown plant setting {k!r}")
            setattr(cfg, k, v)
        self.config = cfg
        if cfg.model not in MODELS:
            raise ValueError(f"unknown plant model {cfg.model!r} (choose from {', '.join(MODELS)})")
        h = check_finite("h", cfg.h)
        if h <= 0:
            raise ValueError(f"h must be > 0, got {cfg.h!r}")
        self.h = h
        self.kernel = compiled.kernel_choice(cfg.kernel)
        # the compiled step's work array: the changing values of the ship, gear, engine and sea live there
        w = np.zeros(compiled.W_SIZE) if self.kernel == "compiled" else None
        self._w = w
        steering = cfg.steering or DEFAULT_STEERING[cfg.model]
        speed = DEFAULT_SPEED[cfg.model] if cfg.speed is None else cfg.speed
        ship_cls = ContainerShip if cfg.model == "container" else NomotoShip
        self.ship: ContainerShip | NomotoShip = ship_cls(
            speed=speed, rpm=cfg.rpm, heading=cfg.heading,
            gear=steering if w is None else compiled._SlotGear(w, steering),
        )
        if w is not None:
            self.ship.engine = compiled._SlotEngine(w, self.ship.engine)
            w[0:10] = self.ship.state
            self.ship.state = w[0:10]
        self.gear = self.ship.gear
        self._advance = self.ship.advance
        self.engine = self.ship.engine
        self.sea = (Sea if w is None else partial(compiled._SlotSea, w))(
            cfg.sea,
            wind_speed=cfg.wind_speed,
            wind_from=cfg.wind_from,
            current_set=cfg.current_set,
            current_drift=cfg.current_drift,
            seed=cfg.seed,
            ship_length=self.ship.length,
            wave_model=cfg.wave_model,
            yaw_inertia=_yaw_inertia(cfg.model),
        )
        lat, lon = check_finite("lat", cfg.lat), check_finite("lon", cfg.lon)
        if not -89.0 <= lat <= 89.0:
            raise ValueError(f"lat must be within +-89 deg, got {lat!r}")
        self._pos = np.array([math.radians(lat), math.radians(lon)])
        # sensors get their own stream, independent of the sea's
        sensor_rng = np.random.default_rng([cfg.seed, 1])
        self.sensors: dict[str, Sensor] = default_suite(sensor_rng, cfg.ideal_sensors)
        # the wind instrument: its own stream (the other sensors' noise does not change with it); last in
        # `sensors`, outside the compiled kernel (which models the four of the default suite)
        self.wind_instrument: WindInstrument | None = None
        if cfg.wind_instrument:
            self.wind_instrument = WindInstrument(np.random.default_rng([cfg.seed, 2]), cfg.ideal_sensors,
                                                  sea=self.sea)
        self.t = 0.0
        self._k = 0
        self._loads = self.sea.loads(h, self.ship.u, self.ship.state[1], self.ship.state[5])
        self.state = self._snapshot()
        self._c: compiled.CompiledStep | None = None
        if w is not None:
            w[10:12] = self._pos
            self._pos = w[10:12]
            w[:18] = self.state
            w[compiled.H] = h
            w[compiled.MODEL] = 0.0 if cfg.model == "container" else 1.0
            w[compiled.SHIP_T] = self.ship.t
            self._c = compiled.CompiledStep(w, self.sea, self.sensors, sensor_rng)
        if self.wind_instrument is not None:
            self.sensors["wind"] = self.wind_instrument

    # --------------------------------------------------------------------------------------------------
    def step(
        self,
        rudder_order: float | None = None,
        rpm_order: float | None = None,
        speed_order: float | None = None,
        stw_order: float | None = None,
    ) -> PlantState:
        """Advance one fixed step h. None orders keep the previous ones. `speed_order` is the telegraph (the
        calm-water table's rpm), `stw_order` the speed governor (holds that speed through the water).

        NaN, infinite or out-of-range orders raise ValueError naming the field; then nothing changes (all
        orders are checked before any is applied, and the step is not taken).
        """
        engine = self.engine
        if stw_order is not None:
            if rpm_order is not None or speed_order is not None:
                raise ValueError("give one of rpm_order, speed_order, stw_order")
            if rudder_order is not None:
                rudder_order = check_finite("rudder_order", rudder_order)
            engine.set_stw_order(check_finite("stw_order", stw_order))
        if rudder_order is not None or rpm_order is not None or speed_order is not None:
            rpm = None
            if rpm_order is not None and speed_order is not None:
                raise ValueError("give rpm_order or speed_order, not both")
            if rudder_order is not None:
                rudder_order = check_finite("rudder_order", rudder_order)
            if rpm_order is not None:
                rpm = self.engine.check_rpm_order(rpm_order)
            elif speed_order is not None:
                rpm = self.engine.rpm_for_speed_order(speed_order)
            if rudder_order is not None:
                self.gear.set_order(rudder_order)
            if rpm is not None:
                self.engine.set_rpm_order(rpm)
        c = self._c
        if c is not None:
            w = c.w
            code = compiled.step(w, c.sea_noise, c.noise)
            if code:
                code = c.resume(code)
                if code:
                    raise ModelDomainError(compiled.domain_message(w))
            self._k += 1
            raw = c.snap.tolist()
            self.t = raw[12]
            self.state = PlantState(raw)
            return self.state
        if engine.stw_order is not None:
            engine.govern(self.state.stw, self.h)
        sea = self.sea
        if sea.quiet:
            loads = sea.still
        else:
            s = self.ship.state
            loads = sea.loads(self.h, s[0], s[1], s[5])
        self._loads = loads
        self._advance(self.h, loads, self._pos)
        self._k += 1
        self.t = self._k * self.h
        self.state = self._snapshot()
        return self.state

    def _snapshot(self) -> PlantState:
        gear = self.gear
        loads = self._loads
        raw = self.ship.state.tolist() + self._pos.tolist()
        raw += (
            self.t,
            gear.angle + gear.sensor_offset,
            gear.order,
            self.engine.rpm_order,
            loads.current_n,
            loads.current_e,
        )
        return PlantState(raw)

    def sensor_readings(self) -> list[Reading]:
        """The readings due at the current time (a failed sensor may give none, stale, spiked or NaN)."""
        if self._c is not None:
            out = self._c.readings(self.t)
            wi = self.wind_instrument
            if wi is not None and wi.due(self.t):
                reading = wi.sample(self.state, self.t)
                if reading is not None:
                    out.append(reading)
            return out
        out = []
        truth = self.state
        for sensor in self.sensors.values():
            if sensor.due(self.t):
                reading = sensor.sample(truth, self.t)
                if reading is not None:
                    out.append(reading)
        return out

    # failures -----------------------------------------------------------------------------------------
    def inject(self, target: str, mode: str, **params: Any) -> None:
        """Inject a failure: ``gear`` (stuck/slow/offset) or a sensor kind (dropout/freeze/spike/nan)."""
        if target == "gear":
            self.gear.fail(mode, params.get("value"))
        elif target in self.sensors:
            self.sensors[target].fail(mode, **params)
        else:
            raise ValueError(f"unknown failure target {target!r} (gear, {', '.join(self.sensors)})")

    def clear(self, target: str, mode: str | None = None) -> None:
        if target == "gear":
            self.gear.clear(mode)
        elif target in self.sensors:
            self.sensors[target].clear()
        else:
            raise ValueError(f"unknown failure target {target!r}")

    @property
    def wave_yaw(self) -> float | None:
        """The wave-frequency part of the heading (rad, `Sea.wave_yaw`), or None when the sea has none (calm,
        the `gauss-markov` wave model): the heading's low-frequency part is `state.heading - wave_yaw`."""
        sea = self.sea
        if sea.wave_sigma == 0.0:
            return None
        return -sea.wave_sigma * sea.wave_z2

    @property
    def length(self) -> float:
        return self.ship.length
