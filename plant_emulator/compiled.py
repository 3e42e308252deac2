"""The compiled plant step: sea loads, steering gear, engine governor, ship kernel, WGS-84 and the sensor
models with their noise in one numba call per `Plant.step` (issue 17).

The Python objects (`plant_emulator.sea.Sea`, `steering_gear.SteeringGear`, `engine.Engine`, the sensors of
`plant_emulator.sensors`) stay the reference: `Plant(..., kernel="python")` or the environment variable
``STAND_PLANT_KERNEL=python`` steps them as before, and `tests/plant/test_plant_compiled.py` checks that the
two paths give the same floats, bit for bit, step by step (calm and rough seas, currents, both ships, the
governor, gear and sensor failures), so that run folders are byte-identical.

How it stays bit-exact:

* one float64 work array `w` holds the plant's changing values; its first 18 slots are `PlantState`'s raw
  layout (the ship's 10 states, lat, lon, t, rudder sensor, rudder order, rpm order, current N, E), so the
  snapshot is one `tolist()`. The gear, the engine and the sea are the reference classes with their changing
  attributes (`angle`, `order`, `rpm_order`, `stw_order`, `wind_speed`, ...) kept in slots of `w`
  (`_SlotGear`, `_SlotEngine`, `_SlotSea`): their methods (orders, failures) run unchanged and write where
  the kernel reads, and what the kernel writes reads back through the same attributes.
* the arithmetic is the reference's, in the same order of operations (numba without fastmath: no
  reassociation, no contraction), with the same libm functions; Python's `round` (half to even) is
  `np.rint` plus 0.0 (Python's `round` returns the integer 0, never -0.0).
* the random streams are the reference's: the sea draws its normals from its own generator in order (one
  array, refilled from the same generator: numpy's `standard_normal(n)` twice is `standard_normal(2 n)`),
  and the four sensors share one generator from which each takes a block of 1,024 when its own block runs
  out (`Sensor.noise`): the kernel keeps that order with one shared buffer and a block start per sensor.
* a sensor sample is computed in the step (its noise drawn) when the last samples were read, otherwise by
  `sensor_readings` itself; the indices it moved are committed when the readings are taken, so a step whose
  readings nobody asks for draws nothing, as in the reference. The failures (dropout, freeze, spike, NaN)
  are applied in Python by the sensor's own `Sensor.finish`.
* the GNSS receiver's speed and course over ground use CPython's `math.hypot`, which is not libm's `hypot`
  (they differ in the last bit in about 0.5 % of cases): the kernel draws the GNSS noise and moves the
  position; the 1 Hz speed and course are finished in Python (`_gnss_values`).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from ._jit import njit
from .container import MAX_ROLL, rk4_step_geo
from .engine import N_MIN_RPM, STW_KP, STW_TI, Engine
from .geo import radii
from .nomoto import _nomoto_step
from .nomoto import yaw_inertia as _nomoto_inertia
from .sea import CN, CX, CY, RHO_AIR, Sea, encounter_frequency, resonator_step
from .sensors import Gnss, Gyro, Reading, RudderSensor, Sensor, SpeedLog
from .steering_gear import SteeringGear, advance

KERNELS = ("compiled", "python")
KERNEL_ENV = "STAND_PLANT_KERNEL"
TWO_PI = 2.0 * math.pi
_DEG = 180.0 / math.pi
_RAD = math.pi / 180.0  # math.radians' factor (CPython: x * (pi / 180))

# ---- the work array ------------------------------------------------------------------------------------
# 0..17: PlantState's raw layout (ship 0..9, lat 10, lon 11, t 12, rudder sensor 13, gear order 14,
# rpm order 15, current N 16, E 17)
T, RSENS, ORDER, RPM_ORDER, CUR_N, CUR_E = 12, 13, 14, 15, 16, 17
K, H, MODEL, SHIP_T = 18, 19, 20, 21
G_ANGLE, G_STUCK, G_FACTOR, G_OFFSET, G_MAXRATE, G_LAG, G_MAX = 22, 23, 24, 25, 26, 27, 28
E_STW, E_FF, E_I, E_NMAX = 29, 30, 31, 32
S_QUIET, S_MEAN, S_GSTD, S_GTC, S_GX, S_WSTD, S_WTC, S_WX = 33, 34, 35, 36, 37, 38, 39, 40
S_FROM, S_AF, S_AL, S_ZW, S_LEN, S_WIND, S_MOMENT, S_I = 41, 42, 43, 44, 45, 46, 47, 48
TAKEN, DUE, PTR, PTR_P, SAMPLED = 49, 50, 51, 52, 53
# the wave resonator (sea.py, wave_model "resonator"): on, peak w0, w0^2/g, the waves' travel direction,
# sigma_psi * I, the unit state z1 z2, the last encounter frequency
S_RES, S_W0, S_WK, S_WTO, S_WGAIN, S_Z1, S_Z2, S_ENC = 54, 55, 56, 57, 58, 59, 60, 61
# the moment's inertia at the present speed (the paper plant: `Sea.inertia_nomoto`) and sigma_psi
S_WNOM, S_WSIG = 62, 63
SENSOR0, SENSOR_SLOTS, N_SENSORS = 64, 24, 4
# per sensor (base SENSOR0 + j * SENSOR_SLOTS): present, period, ideal, 6 parameters, k, block start,
# index, their pending values, 6 outputs
S_PRESENT, S_PERIOD, S_IDEAL, S_PAR, S_K, S_BS, S_IX, S_KP, S_BSP, S_IXP, S_OUT = (
    0, 1, 2, 3, 9, 10, 11, 12, 13, 14, 15)
W_SIZE = SENSOR0 + N_SENSORS * SENSOR_SLOTS
GYRO, LOG, GNSS, RUDDER = 0, 1, 2, 3
BLOCK = 1024  # Sensor._BLOCK
SEA_CHUNK = 1 << 16
SENSOR_CHUNK = 64 * BLOCK

OK, DOMAIN, NEED_SEA, NEED_SENSORS = 0, 1, 2, 3


def kernel_choice(kernel: str | None) -> str:
    """`compiled` or `python`: the given one, else ``$STAND_PLANT_KERNEL``, else `compiled`."""
    k = kernel if kernel is not None else os.environ.get(KERNEL_ENV, "") or "compiled"
    if k not in KERNELS:
        raise ValueError(f"unknown plant kernel {k!r} (choose from {', '.join(KERNELS)})")
    return k


# ---- attributes kept in the work array -----------------------------------------------------------------
class _Slot:
    """A float attribute stored in `obj._w[i]`."""

    def __init__(self, i: int) -> None:
        self.i = i

    def __get__(self, obj: Any, objtype: Any = None) -> Any:
        if obj is None:
            return self
        return obj._w.item(self.i)

    def __set__(self, obj: Any, value: float) -> None:
        obj._w[self.i] = value


class _BoolSlot(_Slot):
    def __get__(self, obj: Any, objtype: Any = None) -> Any:
        if obj is None:
            return self
        return obj._w.item(self.i) != 0.0


class _OptSlot(_Slot):
    """A float or None (NaN in the array)."""

    def __get__(self, obj: Any, objtype: Any = None) -> Any:
        if obj is None:
            return self
        v = obj._w.item(self.i)
        return None if v != v else v

    def __set__(self, obj: Any, value: float | None) -> None:
        obj._w[self.i] = math.nan if value is None else value


class _SlotGear(SteeringGear):
    angle = _Slot(G_ANGLE)
    order = _Slot(ORDER)
    stuck = _BoolSlot(G_STUCK)
    rate_factor = _Slot(G_FACTOR)
    sensor_offset = _Slot(G_OFFSET)

    def __init__(self, w: np.ndarray, profile: Any, angle: float = 0.0) -> None:
        self._w = w
        super().__init__(profile, angle)
        w[G_MAXRATE] = self.profile.max_rate
        w[G_LAG] = self.profile.lag
        w[G_MAX] = self.profile.max_angle


class _SlotEngine(Engine):
    rpm_order = _Slot(RPM_ORDER)
    stw_order = _OptSlot(E_STW)
    _stw_ff = _Slot(E_FF)
    _stw_i = _Slot(E_I)

    def __init__(self, w: np.ndarray, engine: Engine) -> None:
        self._w = w
        super().__init__(engine.table, engine.rpm_order, engine.n_max)
        w[E_NMAX] = self.n_max


class _SlotSea(Sea):
    wind_speed = _Slot(S_WIND)
    wave_moment = _Slot(S_MOMENT)
    wave_z1 = _Slot(S_Z1)
    wave_z2 = _Slot(S_Z2)
    encounter = _Slot(S_ENC)

    def __init__(self, w: np.ndarray, *args: Any, **kwargs: Any) -> None:
        self._w = w
        super().__init__(*args, **kwargs)


# ---- the kernel -------------------------------------------------------------------------------------------
@njit
def _noise(w: np.ndarray, noise: np.ndarray, b: int, sigma: float) -> float:
    """`Sensor.noise` of the sensor at base b (pending indices), from the shared buffer."""
    if w[b + S_IDEAL] != 0.0 or sigma == 0.0:
        return 0.0
    i = int(w[b + S_IXP])
    if i >= BLOCK:
        p = w[PTR_P]
        w[b + S_BSP] = p
        w[PTR_P] = p + BLOCK
        i = 0
    x = noise[int(w[b + S_BSP]) + i]
    w[b + S_IXP] = i + 1
    return sigma * x


@njit
def _quantise(x: float, q: float) -> float:
    return (np.rint(x / q) + 0.0) * q if q > 0.0 else x


@njit
def sample(w: np.ndarray, noise: np.ndarray) -> None:
    """The sensors' samples due at w[T] (pending: taken by `sensor_readings`, committed at the next step)."""
    t = w[T]
    due = 0
    w[PTR_P] = w[PTR]
    for j in range(N_SENSORS):
        b = SENSOR0 + j * SENSOR_SLOTS
        w[b + S_KP] = w[b + S_K]
        w[b + S_BSP] = w[b + S_BS]
        w[b + S_IXP] = w[b + S_IX]
        if w[b + S_PRESENT] == 0.0:
            continue
        period = w[b + S_PERIOD]
        k = w[b + S_K]
        if not t + 1e-9 >= k * period:
            continue
        while t + 1e-9 >= k * period:
            k += 1.0
        w[b + S_KP] = k
        due |= 1 << j
        ideal = w[b + S_IDEAL] != 0.0
        p = b + S_PAR
        o = b + S_OUT
        if j == GYRO:
            heading = w[5] % TWO_PI
            rot = w[2] * math.cos(w[7])
            if ideal:
                w[o] = heading % TWO_PI
                w[o + 1] = rot
            else:
                hdg = heading + w[p + 1] + _noise(w, noise, b, w[p])
                hdg = _quantise(hdg % TWO_PI, w[p + 2]) % TWO_PI
                w[o] = hdg
                w[o + 1] = _quantise(rot + w[p + 4] + _noise(w, noise, b, w[p + 3]), w[p + 5])
        elif j == LOG:
            if ideal:
                w[o] = w[0]
            else:
                w[o] = _quantise(w[0] + w[p + 1] + _noise(w, noise, b, w[p]), w[p + 2])
        elif j == GNSS:
            u, v, psi, phi = w[0], w[1], w[5], w[7]
            c, sn = math.cos(psi), math.sin(psi)
            cphi = math.cos(phi)
            w[o] = u * c - v * sn * cphi + w[CUR_N]
            w[o + 1] = u * sn + v * c * cphi + w[CUR_E]
            w[o + 2] = _noise(w, noise, b, w[p + 1])
            w[o + 3] = _noise(w, noise, b, w[p + 1])
            lat = w[10] * _DEG
            lon = w[11] * _DEG
            if not ideal and w[p] > 0.0:
                m, n = radii(lat * _RAD)
                mn = m * math.pi / 180.0
                me = n * math.cos(lat * _RAD) * math.pi / 180.0
                lat += _noise(w, noise, b, w[p]) / mn
                lon += _noise(w, noise, b, w[p]) / me
            w[o + 4] = lat
            w[o + 5] = lon
        else:
            angle = w[RSENS]
            if ideal:
                w[o] = angle
            else:
                w[o] = _quantise(angle + _noise(w, noise, b, w[p]), w[p + 1])
    w[DUE] = due
    w[TAKEN] = 0.0
    w[SAMPLED] = 1.0


@njit
def _gauss_markov(w: np.ndarray, ix: int, std: float, tc: float, h: float, x: float) -> float:
    if std == 0.0:
        return 0.0
    a = math.exp(-h / tc)
    v = a * w[ix] + std * math.sqrt(1.0 - a * a) * x
    w[ix] = v
    return v


_advance_jit = njit(advance)
_encounter_jit = njit(encounter_frequency)
_resonator_jit = njit(resonator_step)


@njit
def step(w: np.ndarray, sea_noise: np.ndarray, noise: np.ndarray) -> int:
    """One plant step after the orders (`Plant.step`): governor, sea loads, gear, ship, position, snapshot,
    the sensors' samples. Returns OK, DOMAIN (the container ship left its model's domain: raise), or
    NEED_SEA / NEED_SENSORS (nothing done: refill that noise buffer and call again)."""
    eager = w[TAKEN] != 0.0
    if eager:  # the last samples were taken: their noise is spent; sample again after this step
        w[PTR] = w[PTR_P]
        for j in range(N_SENSORS):
            b = SENSOR0 + j * SENSOR_SLOTS
            w[b + S_K] = w[b + S_KP]
            w[b + S_BS] = w[b + S_BSP]
            w[b + S_IX] = w[b + S_IXP]
        w[TAKEN] = 0.0
        w[DUE] = 0.0
    quiet = w[S_QUIET] != 0.0
    si = int(w[S_I])
    res = w[S_RES] != 0.0
    if not quiet and si + (4 if res else 2) > sea_noise.size:
        return NEED_SEA
    if w[PTR] + N_SENSORS * BLOCK > noise.size:
        return NEED_SENSORS
    h = w[H]
    # the speed governor (Engine.govern) on the speed through water of the last snapshot
    stw_order = w[E_STW]
    stw = w[0]
    if stw_order == stw_order and stw == stw:
        e = stw_order - stw
        old = w[E_I]
        i = old + STW_KP * e * h / STW_TI
        rpm = w[E_FF] + STW_KP * e + i
        if rpm > w[E_NMAX]:
            rpm = w[E_NMAX]
            if old < i:
                i = old
        elif rpm < N_MIN_RPM:
            rpm = N_MIN_RPM
            if old > i:
                i = old
        w[E_I] = i
        w[RPM_ORDER] = rpm
    # the sea (Sea.loads)
    fx = fy = fk = fn = 0.0
    cn = w[CUR_N]
    ce = w[CUR_E]
    if not quiet:
        x0 = sea_noise[si]
        x1 = sea_noise[si + 1]
        w[S_I] = si + 2
        g = w[S_MEAN] + _gauss_markov(w, S_GX, w[S_GSTD], w[S_GTC], h, x0)
        wind = g if g > 0.0 else 0.0
        w[S_WIND] = wind
        moment = _gauss_markov(w, S_WX, w[S_WSTD], w[S_WTC], h, x1)
        if res:
            x2 = sea_noise[si + 2]
            x3 = sea_noise[si + 3]
            w[S_I] = si + 4
            if w[S_WGAIN] > 0.0:
                we = _encounter_jit(w[S_W0], w[0], w[S_WTO] - w[5])
                w[S_ENC] = we
                z1, z2 = _resonator_jit(w[S_Z1], w[S_Z2], we, h, x2, x3)
                w[S_Z1] = z1
                w[S_Z2] = z2
                gain = w[S_WSIG] * _nomoto_inertia(w[0]) if w[S_WNOM] != 0.0 else w[S_WGAIN]
                moment += gain * we * we * z2
        w[S_MOMENT] = moment
        fn = moment
        if wind > 0.0:
            psi = w[5]
            c, sn = math.cos(psi), math.sin(psi)
            ug = w[0] + cn * c + ce * sn
            vg = w[1] - cn * sn + ce * c
            towards = w[S_FROM] + math.pi
            uw = wind * math.cos(towards - psi)
            vw = wind * math.sin(towards - psi)
            ur, vr = ug - uw, vg - vw
            q = 0.5 * RHO_AIR * (ur * ur + vr * vr)
            gamma = math.atan2(vr, ur)
            fx = -q * w[S_AF] * CX * math.cos(gamma)
            fy = -q * w[S_AL] * CY * math.sin(gamma)
            fk = w[S_ZW] * fy
            fn -= q * w[S_AL] * w[S_LEN] * CN * math.sin(2.0 * gamma)
    # the steering gear (SteeringGear.step)
    d0 = w[G_ANGLE]
    d1 = d0
    if d0 != w[ORDER] and w[G_STUCK] == 0.0:
        d1 = _advance_jit(d0, w[ORDER], h, w[G_MAXRATE] * w[G_FACTOR], w[G_LAG])
        w[G_ANGLE] = d1
    s = w[0:10]
    pos = w[10:12]
    if w[MODEL] == 0.0:
        ok = rk4_step_geo(s, pos, h, d0, d1, w[RPM_ORDER] / 60.0, fx, fy, fk, fn, cn, ce)
        if not ok:
            return DOMAIN
    else:
        _nomoto_step(s, pos, True, h, d0, d1, fn, cn, ce, w[RPM_ORDER])
    w[SHIP_T] += h
    k = w[K] + 1.0
    w[K] = k
    w[T] = k * h
    w[RSENS] = w[G_ANGLE] + w[G_OFFSET]
    w[SAMPLED] = 0.0
    if eager:
        sample(w, noise)
    return OK


# ---- the Python side ---------------------------------------------------------------------------------------
_KINDS: tuple[tuple[str, type[Sensor]], ...] = (
    ("gyro", Gyro), ("log", SpeedLog), ("gnss", Gnss), ("rudder", RudderSensor))


def supported(sensors: dict[str, Sensor]) -> bool:
    """The kernel models exactly the default suite (`sensors.default_suite`): kinds, classes, order."""
    return [(k, type(s)) for k, s in sensors.items()] == [kc for kc in _KINDS if kc[0] in sensors]


class CompiledStep:
    """The compiled state of one `Plant`: the work array, the noise buffers, the sensors' readings."""

    def __init__(self, w: np.ndarray, sea: Sea, sensors: dict[str, Sensor], rng: np.random.Generator) -> None:
        self.w = w
        self.snap = w[:18]  # PlantState's raw values (a view)
        self.sea = sea
        self.rng = rng  # the sensors' shared generator
        w[S_QUIET] = 1.0 if sea.quiet else 0.0
        w[S_MEAN] = sea.state.wind_speed
        w[S_GSTD], w[S_GTC], w[S_GX] = sea.gust.std, sea.gust.tc, sea.gust.x
        w[S_WSTD], w[S_WTC], w[S_WX] = sea.wave.std, sea.wave.tc, sea.wave.x
        w[S_FROM], w[S_AF], w[S_AL] = sea.wind_from, sea.area_front, sea.area_lateral
        w[S_RES] = 1.0 if sea.resonator else 0.0
        w[S_W0], w[S_WK], w[S_WTO], w[S_WGAIN] = sea.wave_peak, sea.wave_k, sea.wave_to, sea.wave_gain
        w[S_WNOM], w[S_WSIG] = (1.0 if sea.inertia_nomoto else 0.0), sea.wave_sigma
        w[S_ZW], w[S_LEN] = sea.z_wind, sea.length
        # the sea's stream from where the reference stands (its first loads were drawn in Python)
        self.sea_noise = np.array(sea._noise[sea._i:], dtype=float)
        w[S_I] = 0.0
        self.noise = np.empty(0)
        w[PTR] = w[PTR_P] = 0.0
        self.sensors: list[tuple[int, Sensor]] = []
        for j, (kind, _cls) in enumerate(_KINDS):
            b = SENSOR0 + j * SENSOR_SLOTS
            sn = sensors.get(kind)
            if sn is None:
                w[b + S_PRESENT] = 0.0
                continue
            self.sensors.append((j, sn))
            w[b + S_PRESENT] = 1.0
            w[b + S_PERIOD] = sn.period
            w[b + S_IDEAL] = 1.0 if sn.ideal else 0.0
            w[b + S_K] = sn._k
            w[b + S_IX] = sn._i if sn._i < BLOCK else BLOCK
            w[b + S_BS] = -1.0
            par: tuple[float, ...]
            if isinstance(sn, Gyro):
                par = (sn.heading_noise, sn.heading_bias, sn.heading_quantum, sn.rot_noise, sn.rot_bias,
                       sn.rot_quantum)
            elif isinstance(sn, SpeedLog):
                par = (sn.sigma, sn.bias, sn.quantum)
            elif isinstance(sn, Gnss):
                par = (sn.position_noise, sn.velocity_noise)
            else:
                assert isinstance(sn, RudderSensor)
                par = (sn.sigma, sn.quantum)
            w[b + S_PAR:b + S_PAR + len(par)] = par
        self._refill_sensors()

    # noise buffers ----------------------------------------------------------------------------------------
    def _refill_sea(self) -> None:
        w = self.w
        rest = self.sea_noise[int(w[S_I]):]
        self.sea_noise = np.concatenate((rest, self.sea.rng.standard_normal(SEA_CHUNK)))
        w[S_I] = 0.0

    def _refill_sensors(self) -> None:
        """Drop the part of the shared buffer no sensor can read again; draw the next chunk of the stream."""
        w = self.w
        starts = [w[PTR], w[PTR_P]]
        for j, _s in self.sensors:
            b = SENSOR0 + j * SENSOR_SLOTS
            starts += [x for x in (w[b + S_BS], w[b + S_BSP]) if x >= 0.0]
        lo = int(min(starts))
        self.noise = np.concatenate((self.noise[lo:], self.rng.standard_normal(SENSOR_CHUNK)))
        w[PTR] -= lo
        w[PTR_P] -= lo
        for j, _s in self.sensors:
            b = SENSOR0 + j * SENSOR_SLOTS
            for ix in (b + S_BS, b + S_BSP):
                if w[ix] >= 0.0:
                    w[ix] -= lo

    def resume(self, code: int) -> int:
        """After the kernel's `code`: refill what it asked for and step (OK), or DOMAIN."""
        while code in (NEED_SEA, NEED_SENSORS):
            if code == NEED_SEA:
                self._refill_sea()
            else:
                self._refill_sensors()
            code = step(self.w, self.sea_noise, self.noise)
        return int(code)

    # the readings -------------------------------------------------------------------------------------------
    def readings(self, t: float) -> list[Reading]:
        w = self.w
        if w[TAKEN] != 0.0:
            return []
        if w[SAMPLED] == 0.0:  # not sampled in the step (nobody read the last ones): sample now
            if w[PTR] + N_SENSORS * BLOCK > self.noise.size:
                self._refill_sensors()
            sample(w, self.noise)
        w[TAKEN] = 1.0
        due = int(w[DUE])
        out = []
        for j, sensor in self.sensors:
            if due >> j & 1:
                o = SENSOR0 + j * SENSOR_SLOTS + S_OUT
                if j == GYRO:
                    values = {"heading": w.item(o), "rot": w.item(o + 1)}
                elif j == RUDDER:
                    values = {"angle": w.item(o)}
                elif j == LOG:
                    values = {"stw": w.item(o)}
                else:
                    values = _gnss_values(w, o)
                if sensor.failure is None:  # Sensor.finish without a failure
                    sensor._last = values
                    sensor.count += 1
                    out.append(Reading(sensor.kind, t, values))
                else:
                    r = sensor.finish(values, t)
                    if r is not None:
                        out.append(r)
        return out


def _gnss_values(w: np.ndarray, o: int) -> dict[str, float]:
    """`Gnss.measure`'s velocity part from the kernel's truth and noise (CPython's hypot, see above)."""
    gn, ge, n1, n2, lat, lon = w[o:o + 6].tolist()
    sog = math.hypot(gn, ge)
    cog = math.atan2(ge, gn) % TWO_PI
    vn = sog * math.cos(cog) + n1
    ve = sog * math.sin(cog) + n2
    return {"lat": lat, "lon": lon, "cog": math.atan2(ve, vn) % TWO_PI, "sog": math.hypot(vn, ve)}


def domain_message(w: np.ndarray) -> str:
    """The reference's `ModelDomainError` message (`ContainerShip.advance`)."""
    h = w.item(H)
    if abs(w[7]) >= MAX_ROLL:
        return (f"the ship capsized: roll {math.degrees(w[7]):.0f} deg at t = {w.item(SHIP_T) + h:.1f} s "
                f"(speed {math.hypot(w[0], w[1]):.2f} m/s, rudder {math.degrees(w[8]):.1f} deg); the model "
                "is not valid beyond")
    return f"the container model left its domain (u = {float(w[0])!r} m/s, n = {float(w[9])!r} rpm)"
