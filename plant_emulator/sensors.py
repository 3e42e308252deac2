"""Sensor models: each samples the true plant state at its own rate, with its own imperfections.

* gyro compass, ``gyro``, 10 Hz: heading (rad, true, 0..2pi) with noise 0.05 deg (1 sigma), bias 0,
  quantum 0.01 deg; rot (rad/s) with noise 0.01 deg/s, bias 0, quantum 1e-5 rad/s.
* speed log, ``log``, 1 Hz: stw (m/s, through the water), noise 0.02 m/s, quantum 0.01 m/s.
* GNSS, ``gnss``, 1 Hz: lat, lon (deg), cog (rad), sog (m/s); position noise 1.5 m per axis, velocity
  noise 0.03 m/s per axis (COG and SOG from the noisy velocity). Its fix, as the receiver reports it in GGA,
  GSA and GSV (constants of the receiver, not readings): a 3D GPS fix from 10 satellites (`sky`), HDOP 0.9,
  VDOP 1.3, PDOP 1.6 (open sea, a clear sky), antenna 35 m above mean sea level (a container ship's
  wheelhouse top). A NaN position reads as no fix.
* rudder angle sensor, ``rudder``, 10 Hz: angle (rad, + = starboard), noise 0.05 deg, quantum 0.1 deg, plus
  the steering gear's sensor offset failure.
* wind instrument (masthead), ``wind``, 10 Hz (NMEA 2000 130306's 100 ms): the apparent wind, speed (m/s)
  with noise 0.25 m/s and quantum 0.01 m/s, angle off the bow (rad, 0..2pi clockwise, where it blows from)
  with noise 1.5 deg and quantum 0.1 deg (a masthead unit's 0.5 kn and 2-3 deg, the mast's own motion in
  the noise). Only when the plant has one (`PlantConfig.wind_instrument`): it reads the sea's present wind
  (`WindInstrument(rng, sea=...)`), and has its own random stream, so that the other sensors' readings do
  not change with it.

Failures (``sensor.fail(mode, ...)``, ``sensor.clear()``): ``dropout`` (no reading), ``freeze`` (the values of
the last reading before the failure, with new times), ``spike`` (one reading, or `count` readings, offset
by `magnitude` on every value, or on the fields of a dict magnitude), ``nan`` (every value NaN).
`ideal=True` gives noise-free, unquantised, unbiased sensors (the failures still work).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .geo import metres_per_degree

FAILURE_MODES = ("dropout", "freeze", "spike", "nan")
TWO_PI = 2.0 * math.pi


class Reading(NamedTuple):
    kind: str  # gyro | log | gnss | rudder | wind
    t: float  # s, plant time of the sample
    values: dict[str, float]


def _quantise(x: float, q: float) -> float:
    return round(x / q) * q if q > 0.0 else x


class Sensor:
    """Base class: scheduling and failures. Subclasses implement `measure(truth) -> dict`."""

    kind = "sensor"

    def __init__(self, rate_hz: float, rng: np.random.Generator, ideal: bool = False) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"{self.kind} rate must be finite and > 0 Hz, got {rate_hz!r}")
        self.period = 1.0 / rate_hz
        self.rng = rng
        self.ideal = ideal
        self._k = 0  # index of the next due sample: due at k * period
        self.failure: str | None = None
        self._spike: dict[str, float] | float = 0.0
        self._spike_count = 0
        self._frozen: dict[str, float] | None = None
        self._last: dict[str, float] | None = None
        self.count = 0  # readings produced
        self._block: list[float] = []
        self._i = self._BLOCK

    _BLOCK = 1024

    def noise(self, sigma: float) -> float:
        if self.ideal or sigma == 0.0:
            return 0.0
        if self._i >= self._BLOCK:
            self._block = self.rng.standard_normal(self._BLOCK).tolist()
            self._i = 0
        w = self._block[self._i]
        self._i += 1
        return sigma * w

    def measure(self, truth: Any) -> dict[str, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def fail(self, mode: str, magnitude: float | dict[str, float] = 0.0, count: int = 1) -> None:
        if mode not in FAILURE_MODES:
            raise ValueError(f"unknown sensor failure {mode!r} (choose from {', '.join(FAILURE_MODES)})")
        self.failure = mode
        if mode == "freeze":
            self._frozen = None if self._last is None else dict(self._last)
        elif mode == "spike":
            if count < 1:
                raise ValueError(f"spike count must be >= 1, got {count!r}")
            self._spike = magnitude
            self._spike_count = count

    def clear(self) -> None:
        self.failure = None
        self._frozen = None

    def due(self, t: float) -> bool:
        return t + 1e-9 >= self._k * self.period

    def sample(self, truth: Any, t: float) -> Reading | None:
        """The reading due at time t, or None if none is due or the sensor drops out."""
        if not self.due(t):
            return None
        while t + 1e-9 >= self._k * self.period:
            self._k += 1
        return self.finish(self.measure(truth), t)

    def finish(self, values: dict[str, float], t: float) -> Reading | None:
        """The reading of the values measured at time t, with the failure applied (None: a dropout). The
        reference's `sample` and the compiled step (`plant_emulator.compiled`, which measures) share it."""
        mode = self.failure
        if mode == "dropout":
            return None
        if mode == "freeze":
            if self._frozen is None:
                self._frozen = dict(values)
            values = dict(self._frozen)
        elif mode == "nan":
            values = {k: math.nan for k in values}
        elif mode == "spike":
            spike = self._spike
            values = {
                k: v + (spike.get(k, 0.0) if isinstance(spike, dict) else spike) for k, v in values.items()
            }
            self._spike_count -= 1
            if self._spike_count <= 0:
                self.failure = None
        if mode != "nan":
            self._last = values
        self.count += 1
        return Reading(self.kind, t, values)


class Gyro(Sensor):
    kind = "gyro"

    def __init__(
        self,
        rng: np.random.Generator,
        ideal: bool = False,
        rate_hz: float = 10.0,
        heading_noise: float = math.radians(0.05),
        heading_bias: float = 0.0,
        heading_quantum: float = math.radians(0.01),
        rot_noise: float = math.radians(0.01),
        rot_bias: float = 0.0,
        rot_quantum: float = 1e-5,
    ) -> None:
        super().__init__(rate_hz, rng, ideal)
        self.heading_noise, self.heading_bias, self.heading_quantum = (
            heading_noise,
            heading_bias,
            heading_quantum,
        )
        self.rot_noise, self.rot_bias, self.rot_quantum = rot_noise, rot_bias, rot_quantum

    def measure(self, truth: Any) -> dict[str, float]:
        if self.ideal:
            return {"heading": truth.heading % TWO_PI, "rot": truth.rot}
        hdg = truth.heading + self.heading_bias + self.noise(self.heading_noise)
        hdg = _quantise(hdg % TWO_PI, self.heading_quantum) % TWO_PI
        rot = _quantise(truth.rot + self.rot_bias + self.noise(self.rot_noise), self.rot_quantum)
        return {"heading": hdg, "rot": rot}


class SpeedLog(Sensor):
    kind = "log"

    def __init__(
        self,
        rng: np.random.Generator,
        ideal: bool = False,
        rate_hz: float = 1.0,
        noise: float = 0.02,
        bias: float = 0.0,
        quantum: float = 0.01,
    ) -> None:
        super().__init__(rate_hz, rng, ideal)
        self.sigma, self.bias, self.quantum = noise, bias, quantum

    def measure(self, truth: Any) -> dict[str, float]:
        if self.ideal:
            return {"stw": truth.stw}
        return {"stw": _quantise(truth.stw + self.bias + self.noise(self.sigma), self.quantum)}


class Gnss(Sensor):
    kind = "gnss"

    def __init__(
        self,
        rng: np.random.Generator,
        ideal: bool = False,
        rate_hz: float = 1.0,
        position_noise: float = 1.5,
        velocity_noise: float = 0.03,
    ) -> None:
        super().__init__(rate_hz, rng, ideal)
        self.position_noise, self.velocity_noise = position_noise, velocity_noise
        self.quality = 1  # GGA fix quality: 1 = GPS fix (SPS)
        self.fix = 3  # GSA fix type: 3 = 3D
        # the satellites in view, all used: (PRN, elevation deg, azimuth deg, SNR dB-Hz), for GSV
        self.sky: tuple[tuple[int, float, float, float], ...] = (
            (2, 62, 45, 44), (5, 35, 120, 41), (7, 18, 200, 37), (9, 71, 300, 45), (13, 25, 80, 39),
            (16, 44, 250, 42), (20, 12, 330, 35), (24, 53, 160, 43), (29, 30, 20, 40), (30, 8, 280, 33),
        )
        self.prns: tuple[int, ...] = tuple(s[0] for s in self.sky)  # satellites used
        self.hdop, self.vdop, self.pdop = 0.9, 1.3, 1.6
        self.altitude = 35.0  # m, antenna above mean sea level
        self.geoid_separation = 0.0  # m (the plant's sea level is the ellipsoid)

    def measure(self, truth: Any) -> dict[str, float]:
        vn = truth.sog * math.cos(truth.cog) + self.noise(self.velocity_noise)
        ve = truth.sog * math.sin(truth.cog) + self.noise(self.velocity_noise)
        lat, lon = truth.lat, truth.lon
        if not self.ideal and self.position_noise > 0.0:
            mn, me = metres_per_degree(lat)
            lat += self.noise(self.position_noise) / mn
            lon += self.noise(self.position_noise) / me
        return {"lat": lat, "lon": lon, "cog": math.atan2(ve, vn) % TWO_PI, "sog": math.hypot(vn, ve)}


class RudderSensor(Sensor):
    kind = "rudder"

    def __init__(
        self,
        rng: np.random.Generator,
        ideal: bool = False,
        rate_hz: float = 10.0,
        noise: float = math.radians(0.05),
        quantum: float = math.radians(0.1),
    ) -> None:
        super().__init__(rate_hz, rng, ideal)
        self.sigma, self.quantum = noise, quantum

    def measure(self, truth: Any) -> dict[str, float]:
        angle = truth.rudder_sensor
        if self.ideal:
            return {"angle": angle}
        return {"angle": _quantise(angle + self.noise(self.sigma), self.quantum)}


class WindInstrument(Sensor):
    """The apparent wind at the masthead from the sea's present wind (`Sea.wind_speed`, `wind_from`) and the
    ship's motion over ground (`PlantState`: u, v, heading, the current)."""

    kind = "wind"

    def __init__(
        self,
        rng: np.random.Generator,
        ideal: bool = False,
        rate_hz: float = 10.0,
        *,
        sea: Any,
        speed_noise: float = 0.25,
        speed_quantum: float = 0.01,
        angle_noise: float = math.radians(1.5),
        angle_quantum: float = math.radians(0.1),
    ) -> None:
        super().__init__(rate_hz, rng, ideal)
        self.sea = sea
        self.speed_noise, self.speed_quantum = speed_noise, speed_quantum
        self.angle_noise, self.angle_quantum = angle_noise, angle_quantum

    def apparent(self, truth: Any) -> tuple[float, float]:
        """(speed m/s, angle rad off the bow, + = from starboard, -pi..pi) of the true apparent wind."""
        sea = self.sea
        psi = truth[5]
        c, sn = math.cos(psi), math.sin(psi)
        cn, ce = truth[16], truth[17]
        ug = truth[0] + cn * c + ce * sn
        vg = truth[1] - cn * sn + ce * c
        wind = sea.wind_speed
        towards = sea.wind_from + math.pi
        ur = ug - wind * math.cos(towards - psi)
        vr = vg - wind * math.sin(towards - psi)
        return math.hypot(ur, vr), math.atan2(vr, ur)

    def measure(self, truth: Any) -> dict[str, float]:
        speed, angle = self.apparent(truth)
        if self.ideal:
            return {"speed": speed, "angle": angle % TWO_PI}
        speed = max(0.0, _quantise(speed + self.noise(self.speed_noise), self.speed_quantum))
        angle = _quantise((angle + self.noise(self.angle_noise)) % TWO_PI, self.angle_quantum) % TWO_PI
        return {"speed": speed, "angle": angle}


def default_suite(rng: np.random.Generator, ideal: bool = False) -> dict[str, Sensor]:
    return {
        "gyro": Gyro(rng, ideal),
        "log": SpeedLog(rng, ideal),
        "gnss": Gnss(rng, ideal),
        "rudder": RudderSensor(rng, ideal),
    }
