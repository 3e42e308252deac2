"""Sea and weather: current, wind with gusts, wave-induced yaw. Seeded (numpy Generator) and reproducible.

* Current: uniform and constant, `set` (direction it flows towards, true, rad) and `drift` (m/s). It adds to
  the ship's ground velocity (position, COG, SOG); the hull forces act on the speed through the water, so the
  speed log reads speed through water and the GNSS speed over ground.
* Wind: mean speed from a true direction (`wind_from`, rad, where it blows from) plus gusts, a first-order
  Gauss-Markov process (standard deviation `gust_std`, correlation time `gust_time`). Loads from the
  apparent wind (ground velocity against the air) with the usual low-order coefficients
  X = -q A_F c_x cos(g), Y = -q A_L c_y sin(g), N = -q A_L L c_n sin(2g), K = z_w Y, q = 1/2 rho_a V^2,
  g the angle of the apparent wind off the bow, + = from starboard (it pushes the ship to port).
  Areas scaled on the ship's length: A_F = 0.0196 L^2, A_L = 0.098 L^2, z_w = 0.057 L
  (600 m^2, 3000 m^2 and 10 m for the 175 m container ship); c_x = 0.7, c_y = 0.8, c_n = 0.1.
* Wave-induced yaw: a first-order Gauss-Markov yaw moment (filtered white noise) with standard deviation
  `wave_yaw_std` (N m, given for the 175 m ship and scaled by (L/175)^3) and time constant `wave_time`.

Both random processes use the exact discretisation x[k+1] = a x[k] + sigma sqrt(1 - a^2) w[k],
a = exp(-h/T), so their statistics do not depend on the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .container import Loads
from .steering_gear import check_finite

RHO_AIR = 1.225
CX, CY, CN = 0.7, 0.8, 0.1


@dataclass(frozen=True)
class SeaState:
    name: str
    wind_speed: float  # m/s, mean
    gust_std: float  # m/s
    gust_time: float  # s
    wave_yaw_std: float  # N m, for L = 175 m
    wave_time: float  # s
    description: str = ""


PRESETS: dict[str, SeaState] = {
    "calm": SeaState("calm", 0.0, 0.0, 20.0, 0.0, 8.0, "no wind, no waves (Beaufort 0, sea state 0)"),
    "moderate": SeaState(
        "moderate",
        8.0,
        1.5,
        20.0,
        1.5e6,
        8.0,
        "Beaufort 4-5, sea state 4 (wave yaw ~ 0.5 deg of rudder at 7 m/s)",
    ),
    "rough": SeaState(
        "rough",
        15.0,
        3.0,
        15.0,
        5.0e6,
        10.0,
        "Beaufort 7, sea state 6 (wave yaw ~ 1.7 deg of rudder at 7 m/s)",
    ),
}


def get_sea_state(sea: str | SeaState) -> SeaState:
    if isinstance(sea, SeaState):
        return sea
    try:
        return PRESETS[sea]
    except KeyError:
        raise ValueError(f"unknown sea state {sea!r} (choose from {', '.join(PRESETS)})") from None


class _GaussMarkov:
    def __init__(self, std: float, tc: float) -> None:
        self.std = std
        self.tc = tc
        self.x = 0.0

    def step(self, h: float, w: float) -> float:
        if self.std == 0.0:
            return 0.0
        a = math.exp(-h / self.tc)
        self.x = a * self.x + self.std * math.sqrt(1.0 - a * a) * w
        return self.x


class Sea:
    """The environment around one ship. `loads(...)` advances the random processes by h and returns Loads."""

    _BLOCK = 4096

    def __init__(
        self,
        state: str | SeaState = "calm",
        *,
        wind_from: float = 0.0,
        current_set: float = 0.0,
        current_drift: float = 0.0,
        seed: int = 0,
        ship_length: float = 175.0,
    ) -> None:
        self.state = get_sea_state(state)
        self.wind_from = check_finite("wind_from", wind_from)
        self.current_set = check_finite("current_set", current_set)
        self.current_drift = check_finite("current_drift", current_drift)
        if self.current_drift < 0:
            raise ValueError(f"current_drift must be >= 0, got {current_drift!r}")
        self.current_n = self.current_drift * math.cos(self.current_set)
        self.current_e = self.current_drift * math.sin(self.current_set)
        self.rng = np.random.default_rng(seed)
        self._noise = np.empty(0)
        self._i = 0
        s = self.state
        scale = (ship_length / 175.0) ** 3
        self.gust = _GaussMarkov(s.gust_std, s.gust_time)
        self.wave = _GaussMarkov(s.wave_yaw_std * scale, s.wave_time)
        self.length = ship_length
        self.area_front = 0.0196 * ship_length**2
        self.area_lateral = 0.098 * ship_length**2
        self.z_wind = 0.057 * ship_length
        self.wind_speed = s.wind_speed  # current value (mean + gust)
        self.wave_moment = 0.0
        # no wind and no waves: the loads are the constant `still` (current only)
        self.quiet = s.wind_speed == 0.0 and s.gust_std == 0.0 and s.wave_yaw_std == 0.0
        self.still = Loads(0.0, 0.0, 0.0, 0.0, self.current_n, self.current_e)

    def _normal(self) -> float:
        if self._i >= self._noise.size:
            self._noise = self.rng.standard_normal(self._BLOCK)
            self._i = 0
        w = float(self._noise[self._i])
        self._i += 1
        return w

    def loads(self, h: float, u: float, v: float, psi: float) -> Loads:
        """Loads for the next step of h seconds for a ship at (u, v) through the water and heading psi."""
        if self.quiet:
            return self.still
        cn, ce = self.current_n, self.current_e
        s = self.state
        wind = max(0.0, s.wind_speed + self.gust.step(h, self._normal()))
        self.wind_speed = wind
        self.wave_moment = self.wave.step(h, self._normal())
        fx = fy = fk = 0.0
        fn = self.wave_moment
        if wind > 0.0:
            # ship velocity over ground in body axes (through water + current)
            c, sn = math.cos(psi), math.sin(psi)
            ug = u + cn * c + ce * sn
            vg = v - cn * sn + ce * c
            towards = self.wind_from + math.pi
            uw = wind * math.cos(towards - psi)
            vw = wind * math.sin(towards - psi)
            ur, vr = ug - uw, vg - vw  # ship relative to the air
            q = 0.5 * RHO_AIR * (ur * ur + vr * vr)
            gamma = math.atan2(vr, ur)  # apparent wind angle off the bow, + = from starboard
            fx = -q * self.area_front * CX * math.cos(gamma)
            fy = -q * self.area_lateral * CY * math.sin(gamma)
            fk = self.z_wind * fy
            fn -= q * self.area_lateral * self.length * CN * math.sin(2.0 * gamma)
        return Loads(fx, fy, fk, fn, cn, ce)
