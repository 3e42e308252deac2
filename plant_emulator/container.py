"""The Son & Nomoto (1982) high-speed container ship, 4 DOF (surge, sway, roll, yaw) plus rudder and shaft.

Equations and every coefficient as in ``../shared/reference/container-ship.md`` (MSS ``container.m``,
T. Lauvdal 1994 / T. I. Fossen), with the 2022 correction of the propeller inflow,
u_P = u [(1 - w_p) + tau((v + x_p r)^2 + c_pv v + c_pr r)] (older ports have cos(v) in place of u).

State (SI, as in MSS): s = [u v r x y psi p phi delta n] with u, v in m/s, r, p in rad/s, x north and y east
in m, psi (heading, true, clockwise from North, unwrapped) and phi (roll, + = starboard down) in rad, delta
the actual rudder angle in rad and n the shaft speed in rpm. Signs are MSS's and the project's: positive
rudder gives a positive (starboard) yaw rate; no conversion is needed.

Integration: fixed-step RK4 (default h = 0.1 s) of the hull and shaft; the rudder angle comes from the
steering gear object, which is advanced exactly over the step, and enters the four RK4 stages linearly
interpolated between its values at the start and the end of the step. External loads (wind, waves) are held
over a step; a uniform current adds to the ground velocity only (u, v are through the water).

The kernel is written on plain floats with precomputed constants and compiled by numba
(``plant_emulator._jit``); the tests compare it with a straight transcription of ``container.m``
(``plant_emulator.reference``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from math import atan, cos, pi, sin, sqrt
from pathlib import Path

import numpy as np

from ._jit import njit
from .engine import N_MAX_RPM, Engine, SpeedTable
from .geo import advance as geo_advance
from .steering_gear import GearProfile, SteeringGear, check_finite

# ---- main particulars ------------------------------------------------------------------------------------
L = 175.0  # m
RHO = 1025.0  # kg/m^3
G = 9.81
NABLA = 21222.0  # m^3
D = 6.533  # propeller diameter, m
AR = 33.0376  # rudder area, m^2
DELTA_AR = 1.8219  # rudder aspect ratio
GM = 0.3 / L  # primed
T_DED = 0.175  # thrust deduction
MASS = RHO * NABLA  # 21.75e6 kg

# ---- mass and inertia (nondimensional) -------------------------------------------------------------------
M = 0.00792
MX = 0.000238
MY = 0.007049
IX = 0.0000176
JX = 0.0000034
IZ = 0.000456
JZ = 0.000419
ALPHAY = 0.05
LX = 0.0313
LY = 0.0313

# ---- hydrodynamic derivatives ----------------------------------------------------------------------------
XUU, XVR, XVV, XRR, XPHIPHI = -0.0004226, -0.00311, -0.00386, 0.00020, -0.00020
# order: v, r, p, phi, vvv, rrr, vvr, vrr, vvphi, vphiphi, rrphi, rphiphi
YC = (
    -0.0116,
    0.00242,
    0.0,
    -0.000063,
    -0.109,
    0.00177,
    0.0214,
    -0.0405,
    0.04605,
    0.00304,
    0.009325,
    -0.001368,
)
KC = (
    0.0003026,
    -0.000063,
    -0.0000075,
    -0.000021,
    0.002843,
    -0.0000462,
    -0.000588,
    0.0010565,
    -0.0012012,
    -0.0000793,
    -0.000243,
    0.00003569,
)
NC = (
    -0.0038545,
    -0.00222,
    0.000213,
    -0.0001424,
    0.001492,
    -0.00229,
    -0.0424,
    0.00156,
    -0.019058,
    -0.0053766,
    -0.0038592,
    0.0024195,
)
(YV, YR, YP, YPHI, YVVV, YRRR, YVVR, YVRR, YVVPHI, YVPHIPHI, YRRPHI, YRPHIPHI) = YC
(KV, KR, KP, KPHI, KVVV, KRRR, KVVR, KVRR, KVVPHI, KVPHIPHI, KRRPHI, KRPHIPHI) = KC
(NV, NR, NP, NPHI, NVVV, NRRR, NVVR, NVRR, NVVPHI, NVPHIPHI, NRRPHI, NRPHIPHI) = NC

# ---- propeller, rudder, hull interaction -----------------------------------------------------------------
KK = 0.631
EPSILON = 0.921
XR = -0.5
WP = 0.184
TAU = 1.09
XP = -0.526
CPV = 0.0
CPR = 0.0
GA = 0.088
CRR = -0.156
CRRRR = -0.275
CRRRV = 1.96
CRX = 0.71
AH = 0.237
ZR = 0.033
XH = -0.48

# ---- precomputed combinations ----------------------------------------------------------------------------
M11 = M + MX
M22 = M + MY
M32 = -MY * LY
M42 = MY * ALPHAY
M33 = IX + JX
M44 = IZ + JZ
DET_M = M22 * M33 * M44 - M32**2 * M44 - M42**2 * M33
AVY, AVK, AVN = M33 * M44 / DET_M, -M32 * M44 / DET_M, -M42 * M33 / DET_M
ARY, ARK, ARN = -M42 * M33 / DET_M, M32 * M42 / DET_M, (M22 * M33 - M32**2) / DET_M
APY, APK, APN = -M32 * M44 / DET_M, (M22 * M44 - M42**2) / DET_M, M32 * M42 / DET_M
FN_C = -((6.13 * DELTA_AR) / (DELTA_AR + 2.25)) * (AR / L**2)
T_C = 2.0 * D**4 / L**2  # T' = T_C / U^2 * K_T n|n|
W_GM_C = RHO * G * NABLA / (0.5 * RHO * L**2) * GM  # W' GM' = W_GM_C / U^2
ONE_WP = 1.0 - WP
ONE_T = 1.0 - T_DED
KT_C = 8.0 * KK / pi
Y_FN = 1.0 + AH
K_FN = -(1.0 + AH) * ZR
N_FN = XR + AH * XH
MMY = M + MY
MMX = M + MX
MXLX = MX * LX
HALF_RHO_L2 = 0.5 * RHO * L * L
HALF_RHO_L3 = 0.5 * RHO * L**3

MAX_ROLL = math.radians(60.0)  # beyond this the ship has capsized for any practical purpose


class ModelDomainError(RuntimeError):
    """The simulated ship left the model's domain (capsized, stopped, or the numbers diverged)."""


# state indices
IU, IV, IR, IX_, IY_, IPSI, IP, IPHI, IDELTA, IN = range(10)


@njit
def derivatives(
    uu: float,
    vv: float,
    rr: float,
    psi: float,
    pp: float,
    phi: float,
    delta: float,
    n_rpm: float,
    nc_rps: float,
    fx: float,
    fy: float,
    fk: float,
    fn: float,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Time derivatives (du, dv, dr, dx, dy, dpsi, dp, dphi, dn[rpm/s]) at the given state, SI units.

    fx, fy (N) and fk, fn (N m) are external loads in body axes; nc_rps the (limited) shaft order in rps.
    """
    U2 = uu * uu + vv * vv
    U = sqrt(U2)
    inv_U = 1.0 / U
    u = uu * inv_U
    v = vv * inv_U
    r = rr * L * inv_U
    p = pp * L * inv_U
    n = n_rpm * (1.0 / 60.0)  # rps

    # shaft
    if n > 0.3:
        dn = 60.0 * (nc_rps - n) * n / 5.65
    else:
        dn = 60.0 * (nc_rps - n) / 18.83

    v2 = v * v
    r2 = r * r
    phi2 = phi * phi
    # rudder inflow and force
    vR = GA * v + CRR * r + CRRRR * r2 * r + CRRRV * r2 * v
    a = v + XP * r
    uP = u * (ONE_WP + TAU * (a * a + CPV * v + CPR * r))
    J = uP * U / (n * D)
    KT = 0.527 - 0.455 * J
    uR = uP * EPSILON * sqrt(1.0 + KT_C * KT / (J * J))
    alphaR = delta + atan(vR / uR)
    FN = FN_C * (uR * uR + vR * vR) * sin(alphaR)
    T = T_C / U2 * KT * n * abs(n)
    sd = sin(delta)
    FNc = FN * cos(delta)

    inv_f = 1.0 / (HALF_RHO_L2 * U2)
    inv_m = inv_f / L
    vr = v * r
    X = (
        XUU * u * u
        + ONE_T * T
        + XVR * vr
        + XVV * v2
        + XRR * r2
        + XPHIPHI * phi2
        + CRX * FN * sd
        + MMY * vr
        + fx * inv_f
    )
    v3 = v2 * v
    r3 = r2 * r
    vvr = v2 * r
    vrr = v * r2
    vvphi = v2 * phi
    vphiphi = v * phi2
    rrphi = r2 * phi
    rphiphi = r * phi2
    ur = u * r
    Y = (
        YV * v
        + YR * r
        + YP * p
        + YPHI * phi
        + YVVV * v3
        + YRRR * r3
        + YVVR * vvr
        + YVRR * vrr
        + YVVPHI * vvphi
        + YVPHIPHI * vphiphi
        + YRRPHI * rrphi
        + YRPHIPHI * rphiphi
        + Y_FN * FNc
        - MMX * ur
        + fy * inv_f
    )
    K = (
        KV * v
        + KR * r
        + KP * p
        + KPHI * phi
        + KVVV * v3
        + KRRR * r3
        + KVVR * vvr
        + KVRR * vrr
        + KVVPHI * vvphi
        + KVPHIPHI * vphiphi
        + KRRPHI * rrphi
        + KRPHIPHI * rphiphi
        + K_FN * FNc
        + MXLX * ur
        - W_GM_C / U2 * phi
        + fk * inv_m
    )
    N = (
        NV * v
        + NR * r
        + NP * p
        + NPHI * phi
        + NVVV * v3
        + NRRR * r3
        + NVVR * vvr
        + NVRR * vrr
        + NVVPHI * vvphi
        + NVPHIPHI * vphiphi
        + NRRPHI * rrphi
        + NRPHIPHI * rphiphi
        + N_FN * FNc
        + fn * inv_m
    )

    s = U2 / L
    sl = s / L
    du = s * X / M11
    dv = s * (AVY * Y + AVK * K + AVN * N)
    dr = sl * (ARY * Y + ARK * K + ARN * N)
    dp = sl * (APY * Y + APK * K + APN * N)
    cphi = cos(phi)
    cpsi = cos(psi)
    spsi = sin(psi)
    dx = cpsi * uu - spsi * cphi * vv
    dy = spsi * uu + cpsi * cphi * vv
    dpsi = cphi * rr
    return du, dv, dr, dx, dy, dpsi, dp, pp, dn


@njit
def rk4_step(
    s: np.ndarray,
    h: float,
    d0: float,
    d1: float,
    nc_rps: float,
    fx: float,
    fy: float,
    fk: float,
    fn: float,
    cn: float,
    ce: float,
) -> bool:
    """One RK4 step of h seconds, in place. Rudder d0 -> d1 (linear in the step); current (cn, ce) m/s.

    Returns False if the ship left the model's domain (u <= 0, n <= 0, |roll| >= MAX_ROLL, not finite).
    """
    u = s[0]
    v = s[1]
    r = s[2]
    psi = s[5]
    p = s[6]
    phi = s[7]
    n = s[9]
    dm = 0.5 * (d0 + d1)
    hh = 0.5 * h
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = derivatives(u, v, r, psi, p, phi, d0, n, nc_rps, fx, fy, fk, fn)
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = derivatives(
        u + hh * a0,
        v + hh * a1,
        r + hh * a2,
        psi + hh * a5,
        p + hh * a6,
        phi + hh * a7,
        dm,
        n + hh * a8,
        nc_rps,
        fx,
        fy,
        fk,
        fn,
    )
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = derivatives(
        u + hh * b0,
        v + hh * b1,
        r + hh * b2,
        psi + hh * b5,
        p + hh * b6,
        phi + hh * b7,
        dm,
        n + hh * b8,
        nc_rps,
        fx,
        fy,
        fk,
        fn,
    )
    e0, e1, e2, e3, e4, e5, e6, e7, e8 = derivatives(
        u + h * c0,
        v + h * c1,
        r + h * c2,
        psi + h * c5,
        p + h * c6,
        phi + h * c7,
        d1,
        n + h * c8,
        nc_rps,
        fx,
        fy,
        fk,
        fn,
    )
    w = h / 6.0
    s[0] = u + w * (a0 + 2.0 * (b0 + c0) + e0)
    s[1] = v + w * (a1 + 2.0 * (b1 + c1) + e1)
    s[2] = r + w * (a2 + 2.0 * (b2 + c2) + e2)
    s[3] = s[3] + w * (a3 + 2.0 * (b3 + c3) + e3) + h * cn
    s[4] = s[4] + w * (a4 + 2.0 * (b4 + c4) + e4) + h * ce
    s[5] = psi + w * (a5 + 2.0 * (b5 + c5) + e5)
    s[6] = p + w * (a6 + 2.0 * (b6 + c6) + e6)
    s[7] = phi + w * (a7 + 2.0 * (b7 + c7) + e7)
    s[8] = d1
    s[9] = n + w * (a8 + 2.0 * (b8 + c8) + e8)
    return s[0] > 0.0 and s[9] > 0.0 and abs(s[7]) < MAX_ROLL and math.isfinite(s[5])


@njit
def rk4_step_geo(
    s: np.ndarray,
    pos: np.ndarray,
    h: float,
    d0: float,
    d1: float,
    nc_rps: float,
    fx: float,
    fy: float,
    fk: float,
    fn: float,
    cn: float,
    ce: float,
) -> bool:
    """`rk4_step`, then move pos = [lat, lon] (rad) on WGS-84 by the step's north/east displacement.

    Returns False if the ship left the model's domain (u <= 0, n <= 0, |roll| >= MAX_ROLL, not finite).
    """
    x0 = s[3]
    y0 = s[4]
    ok = rk4_step(s, h, d0, d1, nc_rps, fx, fy, fk, fn, cn, ce)
    lat, lon = geo_advance(pos[0], pos[1], s[3] - x0, s[4] - y0)
    pos[0] = lat
    pos[1] = lon
    return ok


@njit
def run_fixed(s: np.ndarray, h: float, steps: int, delta: float, nc_rps: float) -> None:
    """`steps` RK4 steps at a fixed rudder angle and shaft order, no loads (linearisation checks, benches)."""
    for _ in range(steps):
        rk4_step(s, h, delta, delta, nc_rps, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def surge_acceleration(speed: float, rpm: float) -> float:
    """du/dt in steady straight running (v = r = p = phi = delta = 0) at surge speed and shaft speed."""
    return derivatives(speed, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, rpm, rpm / 60.0, 0.0, 0.0, 0.0, 0.0)[0]


def _solve_steady_speed(rpm: float) -> float:
    from scipy.optimize import brentq  # lazily: a start with the solutions cached needs no solver

    return float(brentq(surge_acceleration, 1e-3, 60.0, args=(rpm,), xtol=1e-13, rtol=1e-14))


def _solve_rpm_for_speed(speed: float) -> float:
    from scipy.optimize import brentq

    return float(brentq(lambda n: surge_acceleration(speed, n), 1e-3, 2000.0, xtol=1e-12, rtol=1e-14))


class SolvedCache:
    """The steady-running solutions of the model (`steady_speed`, `rpm_for_speed`, the speed table) kept
    from one start to the next in a small JSON file, keyed on the model: the sha-256 of this module's
    source (every coefficient and equation is in it) and of `engine.py` (the rpm grid's top). A changed
    model misses the cache and solves again; the values are the solver's own floats (JSON keeps a float's
    17 digits, so they come back bit for bit), so a run is the same with the cache or without it.

    Where: ``plant_emulator/__pycache__/`` beside numba's cache of the kernels, or, read-only there,
    ``$XDG_CACHE_HOME/steering-stand`` (``~/.cache``); ``STAND_SOLVED_CACHE=0`` turns it off,
    ``STAND_SOLVED_CACHE=FOLDER`` puts it there."""

    def __init__(self) -> None:
        self._data: dict[str, dict[str, float]] | None = None
        self._dirty = False
        self.path: Path | None = None

    @staticmethod
    def key() -> str:
        here = Path(__file__).resolve()
        h = hashlib.sha256(here.read_bytes())
        h.update((here.parent / "engine.py").read_bytes())
        return h.hexdigest()[:20]

    @staticmethod
    def enabled() -> bool:
        return os.environ.get("STAND_SOLVED_CACHE", "1") not in ("0", "")

    def _folders(self) -> list[Path]:
        given = os.environ.get("STAND_SOLVED_CACHE", "1")
        if given not in ("0", "1", ""):
            return [Path(given)]
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        return [Path(__file__).resolve().parent / "__pycache__", Path(xdg) / "steering-stand"]

    def _load(self) -> dict[str, dict[str, float]]:
        if self._data is None:
            self._data = {"steady_speed": {}, "rpm_for_speed": {}}
            name = f"container-solved-{self.key()}.json"
            for folder in self._folders():
                p = folder / name
                try:
                    got = json.loads(p.read_text())
                except (OSError, ValueError):
                    continue
                if isinstance(got, dict) and all(isinstance(got.get(k), dict) for k in self._data):
                    self._data = {k: {str(a): float(b) for a, b in got[k].items()} for k in self._data}
                    self.path = p
                    break
        return self._data

    def get(self, kind: str, x: float, solve: Callable[[float], float]) -> float:
        if not self.enabled():
            return solve(x)
        table = self._load()[kind]
        k = repr(float(x))
        v = table.get(k)
        if v is None:
            v = table[k] = solve(x)
            self._dirty = True
        return v

    def save(self) -> None:
        """Write what was solved since the last save (atomically: a concurrent start reads the old file
        or the new one); a folder that cannot be written is skipped for the next."""
        if not self._dirty or self._data is None or not self.enabled():
            return
        name = f"container-solved-{self.key()}.json"
        text = json.dumps(self._data, sort_keys=True)
        for folder in self._folders():
            try:
                folder.mkdir(parents=True, exist_ok=True)
                tmp = folder / f".{name}.{os.getpid()}.tmp"
                tmp.write_text(text)
                os.replace(tmp, folder / name)
            except OSError:
                continue
            self.path = folder / name
            self._dirty = False
            return


SOLVED = SolvedCache()


def steady_speed(rpm: float) -> float:
    """Steady straight-line speed (m/s) in calm water at a shaft speed (rpm), from the model itself
    (solved once per model and rpm: `SolvedCache`)."""
    rpm = check_finite("rpm", rpm)
    if rpm <= 0:
        raise ValueError(f"rpm must be > 0, got {rpm!r}")
    return SOLVED.get("steady_speed", rpm, _solve_steady_speed)


def rpm_for_speed(speed: float) -> float:
    """Shaft speed (rpm) that holds `speed` (m/s) in steady straight running, solved on the model (once per
    model and speed: `SolvedCache`)."""
    speed = check_finite("speed", speed)
    if speed <= 0:
        raise ValueError(f"speed must be > 0, got {speed!r}")
    v = SOLVED.get("rpm_for_speed", speed, _solve_rpm_for_speed)
    SOLVED.save()
    return v


_TABLE: SpeedTable | None = None


def speed_table() -> SpeedTable:
    """Steady speed at 5..160 rpm in 1 rpm steps, computed from the model (cached in the process, and from
    one start to the next by `SolvedCache`)."""
    global _TABLE
    if _TABLE is None:
        _TABLE = SpeedTable.from_model(steady_speed, np.arange(5.0, N_MAX_RPM + 0.5, 1.0))
        SOLVED.save()
    return _TABLE


@dataclass
class Loads:
    """External loads for one step: body-axis forces (N) and moments (N m), and the current (m/s N, E)."""

    fx: float = 0.0
    fy: float = 0.0
    fk: float = 0.0
    fn: float = 0.0
    current_n: float = 0.0
    current_e: float = 0.0


NO_LOADS = Loads()


class ShipStep:
    """The `step(dt, rudder_order, rpm_order)` shape both ships share; each provides `advance`."""

    gear: SteeringGear
    engine: Engine

    def step(
        self,
        dt: float,
        rudder_order: float | None = None,
        rpm_order: float | None = None,
        loads: Loads = NO_LOADS,
        pos: np.ndarray | None = None,
    ) -> np.ndarray:
        """Advance dt seconds (one RK4 step). None orders keep the previous ones. Returns the state.

        `pos` (optional): [lat, lon] in rad, moved in place on WGS-84 with the ship.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        if rudder_order is not None:
            self.gear.set_order(rudder_order)
        if rpm_order is not None:
            self.engine.set_rpm_order(rpm_order)
        return self.advance(dt, loads, pos)

    def advance(self, dt: float, loads: Loads = NO_LOADS, pos: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError


class ContainerShip(ShipStep):
    """The nonlinear container ship with its steering gear and engine: ``step(dt, rudder_order, rpm_order)``.

    It cannot start from rest: it starts in steady straight running at `speed` (u = speed, n = the rpm
    that holds it), or at the steady speed of `rpm` if given.
    """

    model = "container"
    length = L
    mass = MASS

    def __init__(
        self,
        speed: float = 7.0,
        rpm: float | None = None,
        heading: float = 0.0,
        gear: str | GearProfile | SteeringGear = "mss",
    ) -> None:
        if rpm is not None:
            rpm = check_finite("rpm", rpm)
            speed = steady_speed(rpm)
        else:
            speed = check_finite("speed", speed)
            if speed <= 0:
                raise ValueError(f"speed must be > 0 (the model cannot start from rest), got {speed!r}")
            rpm = rpm_for_speed(speed)
        if rpm > N_MAX_RPM:
            raise ValueError(f"speed {speed!r} m/s needs {rpm:.1f} rpm, above the engine's {N_MAX_RPM:g}")
        self.gear = gear if isinstance(gear, SteeringGear) else SteeringGear(gear)
        self.engine = Engine(speed_table(), rpm)
        self.state = np.zeros(10)
        self.state[IU] = speed
        self.state[IPSI] = check_finite("heading", heading)
        self.state[IDELTA] = self.gear.angle
        self.state[IN] = rpm
        self.t = 0.0


    def advance(self, dt: float, loads: Loads = NO_LOADS, pos: np.ndarray | None = None) -> np.ndarray:
        """`step` without order handling or checks of dt (the caller has validated dt once)."""
        gear = self.gear
        d0 = gear.angle
        d1 = gear.step(dt)
        s = self.state
        nc = self.engine.rpm_order / 60.0
        if pos is None:
            ok = rk4_step(
                s, dt, d0, d1, nc, loads.fx, loads.fy, loads.fk, loads.fn, loads.current_n, loads.current_e
            )
        else:
            ok = rk4_step_geo(
                s,
                pos,
                dt,
                d0,
                d1,
                nc,
                loads.fx,
                loads.fy,
                loads.fk,
                loads.fn,
                loads.current_n,
                loads.current_e,
            )
        if not ok:
            if abs(s[IPHI]) >= MAX_ROLL:
                raise ModelDomainError(
                    f"the ship capsized: roll {math.degrees(s[IPHI]):.0f} deg at t = {self.t + dt:.1f} s "
                    f"(speed {self.speed:.2f} m/s, rudder {math.degrees(s[IDELTA]):.1f} deg); the model is "
                    "not valid beyond"
                )
            raise ModelDomainError(
                f"the container model left its domain (u = {float(s[IU])!r} m/s, n = {float(s[IN])!r} rpm)"
            )
        self.t += dt
        return s

    # views of the state -----------------------------------------------------------------------------
    @property
    def u(self) -> float:
        return float(self.state[IU])

    @property
    def v(self) -> float:
        return float(self.state[IV])

    @property
    def r(self) -> float:
        return float(self.state[IR])

    @property
    def speed(self) -> float:
        return math.hypot(self.state[IU], self.state[IV])

    @property
    def heading(self) -> float:
        return float(self.state[IPSI]) % (2.0 * math.pi)

    @property
    def rpm(self) -> float:
        return float(self.state[IN])
