"""Sea and weather: current, wind with gusts, wave-induced yaw. Seeded (numpy Generator) and reproducible.

* Current: uniform and constant, `set` (direction it flows towards, true, rad) and `drift` (m/s). It adds to
  the ship's ground velocity (position, COG, SOG); the hull forces act on the speed through the water, so the
  speed log reads speed through water and the GNSS speed over ground.
* Sea state: WMO code 0..9 (`SEA_STATES`: wave height, the Beaufort wind of its fully developed sea, gusts,
  wave yaw), by number or WMO name (`sea_state_number`); an explicit wind (`wind_speed`) replaces the
  row's wind and keeps its waves.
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
from dataclasses import dataclass, replace

import numpy as np

from .container import Loads
from .steering_gear import check_finite

RHO_AIR = 1.225
CX, CY, CN = 0.7, 0.8, 0.1


@dataclass(frozen=True)
class SeaState:
    """One row of the sea-state table (`SEA_STATES`), or that row with an explicit wind (`with_wind`)."""

    name: str
    wind_speed: float  # m/s, mean
    gust_std: float  # m/s
    gust_time: float  # s
    wave_yaw_std: float  # N m, for L = 175 m
    wave_time: float  # s
    description: str = ""
    state: int = 0  # WMO sea state code 0..9
    wave_height: float = 0.0  # m, the significant wave height the row stands for (in its WMO range)
    beaufort: str = "0"  # the Beaufort force(s) whose fully developed sea this is

    def with_wind(self, wind_speed: float) -> SeaState:
        """The same waves under an explicit mean wind (m/s): gusts scale with it (`GUST_INTENSITY`)."""
        w = check_finite("wind_speed", wind_speed)
        if not 0.0 <= w <= 60.0:
            raise ValueError(f"wind_speed {wind_speed!r} m/s outside 0..60")
        return replace(self, wind_speed=w, gust_std=GUST_INTENSITY * w,
                       description=f"{self.description}; wind {w:g} m/s given")


#: gusts: standard deviation of the wind speed over its mean (20 %, open sea at bridge height)
GUST_INTENSITY = 0.2


def _row(state: int, name: str, lo: float, hi: float | None, hs: float, bft: str, wind: float,
         wave_yaw: float) -> SeaState:
    waves = "0 m" if hi == 0.0 else f"{lo:g}-{hi:g} m" if hi is not None else f"over {lo:g} m"
    return SeaState(
        name, wind, GUST_INTENSITY * wind, 20.0 if state <= 4 else 15.0, wave_yaw, 4.0 + state,
        f"sea state {state} ({name}, waves {waves}), Beaufort {bft}, wind {wind:g} m/s",
        state, hs, bft,
    )


# The sea states of the WMO code (table 3700: the significant wave height ranges and their names) with the
# wind of the Beaufort force whose fully developed sea it is (WMO Beaufort scale: the middle of the force's
# mean-wind range, m/s at 10 m; a state that spans two forces takes the middle of both). The wave yaw moment
# grows with the wave height, about 0.8-1 MN m per metre for the 175 m ship (state 4: 1.5 MN m, about 0.5 deg
# of rudder at 7 m/s; state 6: 5 MN m, about 1.7 deg); its correlation time with the wave period, 4 s + 1 s
# per state. The one table of the project: the stand's `[sea] state` and `ship-plant run --sea` read it.
SEA_STATES: tuple[SeaState, ...] = (
    _row(0, "calm (glassy)", 0.0, 0.0, 0.0, "0", 0.0, 0.0),
    _row(1, "calm (rippled)", 0.0, 0.1, 0.05, "1", 0.9, 0.05e6),
    _row(2, "smooth", 0.1, 0.5, 0.3, "2-3", 3.5, 0.25e6),
    _row(3, "slight", 0.5, 1.25, 0.875, "4", 6.7, 0.7e6),
    _row(4, "moderate", 1.25, 2.5, 1.875, "5", 9.4, 1.5e6),
    _row(5, "rough", 2.5, 4.0, 3.25, "6", 12.3, 2.9e6),
    _row(6, "very rough", 4.0, 6.0, 5.0, "7", 15.5, 5.0e6),
    _row(7, "high", 6.0, 9.0, 7.5, "8-9", 20.8, 7.5e6),
    _row(8, "very high", 9.0, 14.0, 11.5, "10", 26.5, 11.0e6),
    _row(9, "phenomenal", 14.0, None, 14.0, "11-12", 32.7, 14.0e6),
)

#: the WMO names as aliases of their states (``calm`` is 0; ``very-rough`` = ``very rough`` = 6)
ALIASES: dict[str, int] = {"calm": 0, **{r.name.replace(" ", "-"): r.state for r in SEA_STATES[2:]}}

#: the names as sea states (older callers: ``PRESETS["moderate"]``)
PRESETS: dict[str, SeaState] = {name: SEA_STATES[k] for name, k in ALIASES.items()}

VOCABULARY = "0-9 (WMO sea state) or its name: " + ", ".join(ALIASES)


def sea_state_number(sea: int | str) -> int:
    """The WMO code 0..9 of a sea state given as a number (``4``, ``"4"``) or a WMO name (``"moderate"``)."""
    if isinstance(sea, bool):
        raise ValueError(f"unknown sea state {sea!r} (expected {VOCABULARY})")
    if isinstance(sea, int):
        k = sea
    else:
        text = str(sea).strip().lower().replace("_", "-").replace(" ", "-")
        if text.isdigit():
            k = int(text)
        elif text in ALIASES:
            k = ALIASES[text]
        else:
            raise ValueError(f"unknown sea state {sea!r} (expected {VOCABULARY})")
    if not 0 <= k <= 9:
        raise ValueError(f"sea state {sea!r} outside 0..9 (expected {VOCABULARY})")
    return k


def get_sea_state(sea: int | str | SeaState, wind_speed: float | None = None) -> SeaState:
    """The table row of `sea` (`sea_state_number`), with `wind_speed` (m/s) instead of the row's wind when
    given; a `SeaState` passes through (with the wind, if given)."""
    s = sea if isinstance(sea, SeaState) else SEA_STATES[sea_state_number(sea)]
    return s if wind_speed is None else s.with_wind(wind_speed)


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
        state: int | str | SeaState = 0,
        *,
        wind_speed: float | None = None,
        wind_from: float = 0.0,
        current_set: float = 0.0,
        current_drift: float = 0.0,
        seed: int = 0,
        ship_length: float = 175.0,
    ) -> None:
        self.state = get_sea_state(state, wind_speed)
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
