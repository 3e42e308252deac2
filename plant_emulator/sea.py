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
* Wave-induced yaw, `wave_model` (issue 12):
  - ``"resonator"`` (the default): the first-order wave yaw moment as a narrow-band process at the
    encounter frequency, Fossen's linear wave response approximation (Handbook of Marine Craft
    Hydrodynamics and Motion Control, 2011, section 8.2): white noise through
    H(s) = s / (s^2 + 2 zeta w_e s + w_e^2), zeta = `WAVE_DAMPING` (0.1). The peak of the sea: the
    Pierson-Moskowitz peak frequency w_0 = 0.4 sqrt(g / Hs) (Hs the row's significant wave height; peak
    period about 5 sqrt(Hs) s: 11 s in sea state 6, 7 s in sea state 4), shifted to the encounter frequency
    by the ship's speed through the water u and its heading psi against the waves' direction of travel
    (the waves come from where the wind blows from, `wind_from`: a fully developed sea):
    w_e = |w_0 - w_0^2 u cos(beta) / g|, beta = wind_from + pi - psi (0 following, pi head seas), held at
    `MIN_ENCOUNTER` (0.3 rad/s) or above (a ship that runs with the waves near their speed is not modelled).
    Its amplitude is set by the yaw it gives the ship, not by a moment: the standard deviation of the
    wave-frequency heading is `WAVE_YAW_DEG_PER_M` (0.1 deg) per metre of Hs (sea state 4: 0.19 deg,
    sea state 6: 0.5 deg, a significant yaw amplitude 2 sigma of about 1 deg), so the moment's standard
    deviation is sigma_psi I w_e^2 with I the ship's effective yaw inertia (`yaw_inertia`, kg m^2: the
    container ship's 0.5 rho L^5 / a_rn, 7.3e10; the paper plant's, ``"nomoto"``, at the present speed:
    `nomoto.yaw_inertia`, 1.05e11 at 0.4 U_nom to 5.2e11 at U_nom; held at its U_nom value, as before
    issue 12's seapaper, the paper plant's wave yaw was 5 times the sea state's at the harbour speed 0.4
    U_nom and the run's low-frequency heading kept most of it). Plus the slowly varying wave
    drift: the old Gauss-Markov moment at `DRIFT_SHARE` (a quarter) of its standard deviation.
    Exact discretisation of the resonator at the present w_e every step (transition matrix Phi and the
    noise's covariance Q = P - Phi P Phi^T of the stationary P), two normals per step.
  - ``"gauss-markov"`` (before issue 12's sea model; reproduces the old run folders): a first-order
    Gauss-Markov yaw moment (filtered white noise) with standard deviation `wave_yaw_std` (N m, given for
    the 175 m ship and scaled by (L/175)^3) and time constant `wave_time`: broadband, no wave period, most
    of its power below 0.1 rad/s (`bench/bench_sea_spectrum.py`).

The first-order random processes use the exact discretisation x[k+1] = a x[k] + sigma sqrt(1 - a^2) w[k],
a = exp(-h/T), so their statistics do not depend on the step. Normals drawn per step (one stream, in
order): the gust, the Gauss-Markov moment (old: the wave yaw; resonator: the drift), then the resonator's two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .container import Loads
from .nomoto import U_NOM
from .nomoto import yaw_inertia as nomoto_yaw_inertia
from .steering_gear import check_finite

RHO_AIR = 1.225
CX, CY, CN = 0.7, 0.8, 0.1
G = 9.81

#: the wave yaw models (`Sea(wave_model=...)`, the scenario's ``[sea] wave_model``); the first is the default
WAVE_MODELS = ("resonator", "gauss-markov")
WAVE_DAMPING = 0.1  # the resonator's relative damping (Fossen: 0.05-0.1)
WAVE_YAW_DEG_PER_M = 0.1  # wave-frequency heading, standard deviation per metre of significant wave height
DRIFT_SHARE = 0.25  # the wave drift: the old Gauss-Markov moment's standard deviation times this
MIN_ENCOUNTER = 0.3  # rad/s, the lowest encounter frequency modelled
#: the container ship's effective yaw inertia for the wave moment (0.5 rho L^5 / a_rn of
#: `plant_emulator.container`, 175 m): the default of `Sea(yaw_inertia=...)`, scaled by (L/175)^5
YAW_INERTIA_175 = 7.2776e10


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


def peak_frequency(hs: float) -> float:
    """The Pierson-Moskowitz peak frequency (rad/s) of a fully developed sea of significant height hs (m)."""
    return 0.4 * math.sqrt(G / hs) if hs > 0.0 else 0.0


def encounter_frequency(w0: float, u: float, beta: float) -> float:
    """w_e = |w0 - w0^2 u cos(beta) / g| (rad/s) at speed u, beta the waves' travel against the heading
    (0 following, pi head seas), held at `MIN_ENCOUNTER` or above."""
    we = abs(w0 - w0 * w0 / G * u * math.cos(beta))
    return we if we > MIN_ENCOUNTER else MIN_ENCOUNTER


def resonator_step(z1: float, z2: float, we: float, h: float, n1: float, n2: float) -> tuple[float, float]:
    """One exact step of the unit-variance wave resonator z1' = z2, z2' = -we^2 z1 - 2 zeta we z2 + noise
    (stationary: var z1 = 1/we^2, var z2 = 1): z <- Phi z + chol(P - Phi P Phi^T) (n1, n2)."""
    zw = WAVE_DAMPING * we
    wd = we * math.sqrt(1.0 - WAVE_DAMPING * WAVE_DAMPING)
    e = math.exp(-zw * h)
    c = math.cos(wd * h)
    sn = math.sin(wd * h)
    f11 = e * (c + zw / wd * sn)
    f12 = e * sn / wd
    f21 = -e * we * we * sn / wd
    f22 = e * (c - zw / wd * sn)
    p1 = 1.0 / (we * we)
    q11 = p1 - (f11 * f11 * p1 + f12 * f12)
    q12 = -(f11 * f21 * p1 + f12 * f22)
    q22 = 1.0 - (f21 * f21 * p1 + f22 * f22)
    l11 = math.sqrt(q11) if q11 > 0.0 else 0.0
    l21 = q12 / l11 if l11 > 0.0 else 0.0
    r22 = q22 - l21 * l21
    l22 = math.sqrt(r22) if r22 > 0.0 else 0.0
    return f11 * z1 + f12 * z2 + l11 * n1, f21 * z1 + f22 * z2 + l21 * n1 + l22 * n2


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
        wave_model: str = WAVE_MODELS[0],
        yaw_inertia: float | str | None = None,
    ) -> None:
        if wave_model not in WAVE_MODELS:
            raise ValueError(f"unknown wave model {wave_model!r} (choose from {', '.join(WAVE_MODELS)})")
        self.wave_model = wave_model
        self.resonator = wave_model == "resonator"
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
        # the Gauss-Markov moment: the wave yaw (gauss-markov) or the wave drift (resonator, smaller)
        share = DRIFT_SHARE if self.resonator else 1.0
        self.wave = _GaussMarkov(s.wave_yaw_std * scale * share, s.wave_time)
        # the resonator: peak frequency, w0^2/g, the waves' travel direction, sigma_psi * I, its state
        # "nomoto": the paper plant's inertia at the present speed (`nomoto.yaw_inertia`), which changes with
        # speed (its Table 1); `wave_gain` then holds it at U_nom, for the record
        self.inertia_nomoto = yaw_inertia == "nomoto"
        if isinstance(yaw_inertia, str) and not self.inertia_nomoto:
            raise ValueError(f"unknown yaw inertia {yaw_inertia!r} (a number in kg m^2, or 'nomoto')")
        inertia = (YAW_INERTIA_175 * (ship_length / 175.0) ** 5 if yaw_inertia is None
                   else nomoto_yaw_inertia(U_NOM) if isinstance(yaw_inertia, str) else yaw_inertia)
        self.wave_peak = peak_frequency(s.wave_height) if self.resonator else 0.0
        self.wave_k = self.wave_peak * self.wave_peak / G
        self.wave_to = self.wind_from + math.pi
        # sigma_psi (rad): the standard deviation of the wave-frequency heading (`wave_yaw`)
        self.wave_sigma = (math.radians(WAVE_YAW_DEG_PER_M * s.wave_height)
                           if self.resonator and s.wave_yaw_std > 0.0 else 0.0)
        self.wave_gain = self.wave_sigma * inertia
        self.wave_z1 = 0.0
        self.wave_z2 = 0.0
        self.encounter = 0.0  # rad/s, the last step's encounter frequency (resonator)
        self.length = ship_length
        self.area_front = 0.0196 * ship_length**2
        self.area_lateral = 0.098 * ship_length**2
        self.z_wind = 0.057 * ship_length
        self.wind_speed = s.wind_speed  # current value (mean + gust)
        self.wave_moment = 0.0
        # no wind and no waves: the loads are the constant `still` (current only)
        self.quiet = s.wind_speed == 0.0 and s.gust_std == 0.0 and s.wave_yaw_std == 0.0
        self.still = Loads(0.0, 0.0, 0.0, 0.0, self.current_n, self.current_e)

    @property
    def wave_yaw(self) -> float:
        """The wave-frequency heading (rad) the resonator's moment gives the ship now: the yaw inertia's
        answer to the moment sigma_psi I w_e^2 z2, narrow-band at w_e, is -sigma_psi z2 (psi'' = M / I; for
        z2 at w_e, psi = -M / (I w_e^2)). Fossen's split of the heading into its low-frequency part (what the
        rudder governs) and this wave-frequency part (which no autopilot removes): the stand's
        `heading_lf_deg` is the heading minus it. The ship's own yaw damping adds a lag of about 10-15 deg
        at w_e that this leaves in the low-frequency heading (about a fifth of sigma_psi). 0 without the
        resonator's waves (`wave_sigma` 0)."""
        return -self.wave_sigma * self.wave_z2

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
        if self.resonator:
            n1 = self._normal()
            n2 = self._normal()
            if self.wave_gain > 0.0:
                we = encounter_frequency(self.wave_peak, float(u), float(self.wave_to - psi))
                self.encounter = we
                self.wave_z1, self.wave_z2 = resonator_step(self.wave_z1, self.wave_z2, we, h, n1, n2)
                gain = (self.wave_sigma * nomoto_yaw_inertia(float(u)) if self.inertia_nomoto
                        else self.wave_gain)
                self.wave_moment += gain * we * we * self.wave_z2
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
