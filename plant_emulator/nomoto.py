"""The paper's plant: the first-order Nomoto models of Hammoud's Table 1, scheduled in speed.

    psi/delta = K / (s (1 + T s)),  i.e.  T dr/dt + r = K delta,  dpsi/dt = r

K and T are interpolated linearly in speed between the four working points (U/U_nom = 0.5, 0.8, 1.2, 1.5,
U_nom = 12.75 m/s, L = 230.66 m) and held constant outside them. The same steering gear objects as for the
container ship drive it.

Sign conversion (done exactly once, here, in `table1()`): the paper's K < 0 comes from its rudder sign
(positive rudder turns the bow to port). In the project convention (positive rudder = bow to starboard =
positive yaw rate) K_project = -K_paper.

Typo: the third point's K is printed as -0.553; the controller gains in its own column (K_i = 1/(3 beta^2 K),
K_p = (8 beta/3 + T)/(3 beta^2 K) with beta = 40) need -0.0553, which is used here (`K3_PRINTED` keeps the
printed value for the record).

What the paper does not give, and this plant assumes (documented in docs/plant.md): the speed dynamics,
a first-order lag of `SPEED_TIME_CONSTANT` s towards the steady speed of the shaft order; a linear
propeller law, steady speed = U_nom * rpm / `RPM_AT_U_NOM`; no sway, no roll. Wind and wave yaw moments
act through an equivalent rudder angle delta_w = N / (1/2 rho L^3 U^2 N_delta') with Lcontainer's
N_delta' = 0.00126 (the paper's ship has no published rudder derivative); a current adds to the ground
velocity. A moment so meets the inertia c u^2 T / K (`yaw_inertia`), which Table 1 makes change with speed:
the sea sizes its wave moment with it at the present speed (docs/plant.md, "The sea on the paper plant").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from .container import NO_LOADS, Loads, ShipStep
from .engine import N_MAX_RPM, Engine, SpeedTable
from .geo import advance as geo_advance
from .steering_gear import GearProfile, SteeringGear, check_finite

U_NOM = 12.75  # m/s
L_PAPER = 230.66  # m
MASS_PAPER = 46.7e6  # kg
RHO_PAPER = 1014.0  # kg/m^3: matches m' and the paper's mass (container-ship.md section 11)

# Table 1 as the paper prints it (paper sign), with point 3's K corrected from -0.553 to -0.0553.
TABLE1_PAPER_SIGN: tuple[tuple[float, float, float], ...] = (
    (0.5, -0.0129, 6.6299),
    (0.8, -0.0254, 12.1056),
    (1.2, -0.0553, 20.7414),
    (1.5, -0.1046, 33.2830),
)
K3_PRINTED = -0.553

RPM_AT_U_NOM = 100.0  # assumed linear propeller law
SPEED_TIME_CONSTANT = 120.0  # s, assumed
N_DELTA_PRIMED = 0.00126  # Lcontainer's b'[1], for the equivalent rudder angle of a yaw moment


@dataclass(frozen=True)
class NomotoPoint:
    speed_ratio: float
    speed: float  # m/s
    K: float  # 1/s, project sign (positive rudder -> positive yaw rate)
    T: float  # s


def table1() -> tuple[NomotoPoint, ...]:
    """Table 1 in the project's sign convention: the one place where the paper's rudder sign is converted."""
    return tuple(NomotoPoint(ratio, ratio * U_NOM, -k_paper, t) for ratio, k_paper, t in TABLE1_PAPER_SIGN)


_POINTS = table1()
_SPEEDS = np.array([p.speed for p in _POINTS])
_KS = np.array([p.K for p in _POINTS])
_TS = np.array([p.T for p in _POINTS])


_SP = tuple(float(x) for x in _SPEEDS)
_KP = tuple(float(x) for x in _KS)
_TP = tuple(float(x) for x in _TS)


@njit
def nomoto_parameters(speed: float) -> tuple[float, float]:
    """(K [1/s], T [s]) at `speed` m/s: linear between the working points, held outside them."""
    sp = _SP
    if speed <= sp[0]:
        return _KP[0], _TP[0]
    if speed >= sp[-1]:
        return _KP[-1], _TP[-1]
    i = 0
    while speed > sp[i + 1]:
        i += 1
    w = (speed - sp[i]) / (sp[i + 1] - sp[i])
    return _KP[i] + w * (_KP[i + 1] - _KP[i]), _TP[i] + w * (_TP[i + 1] - _TP[i])


def steady_speed(rpm: float) -> float:
    return U_NOM * rpm / RPM_AT_U_NOM


def rpm_for_speed(speed: float) -> float:
    return speed * RPM_AT_U_NOM / U_NOM


def speed_table() -> SpeedTable:
    rpms = np.arange(5.0, N_MAX_RPM + 0.5, 5.0)
    return SpeedTable.from_model(steady_speed, rpms)


_NO_POS = np.zeros(2)
_HALF_RHO_L3_ND = 0.5 * RHO_PAPER * L_PAPER**3 * N_DELTA_PRIMED


@njit
def yaw_inertia(speed: float) -> float:
    """The plant's effective yaw inertia (kg m^2) at `speed` m/s, as a yaw moment N meets it: N enters as the
    equivalent rudder N / (c u^2) (c = 1/2 rho L^3 N_delta'), and T r' + r = K delta, so r' = N K / (c u^2 T):
    I = c u^2 T / K. Table 1's K/T hardly changes with speed (0.0019-0.0031 1/s^2) while c u^2 does (with
    u^2), so I does: 1.05e11 at 0.4-0.5 U_nom, 5.2e11 at U_nom, 9.1e11 at 1.5 U_nom (a hull's own inertia
    would not change; the paper's models give no other). The sea's wave moment is sized with it at the
    present speed (`plant_emulator.sea.Sea`, `yaw_inertia="nomoto"`), so that its wave yaw is the sea
    state's at every speed."""
    k, t = nomoto_parameters(speed)
    return _HALF_RHO_L3_ND * speed * speed * t / k


@njit
def _nomoto_step(
    s: np.ndarray,
    pos: np.ndarray,
    move: bool,
    dt: float,
    d0: float,
    d1: float,
    fn: float,
    cn: float,
    ce: float,
    rpm: float,
) -> None:
    u = s[0]
    r = s[2]
    psi = s[5]
    s[8] = d1  # the actual rudder angle (before the equivalent wave rudder is added)
    s[9] = rpm
    if fn != 0.0:  # yaw moment as an equivalent rudder angle
        dw = fn / (_HALF_RHO_L3_ND * u * u)
        d0 += dw
        d1 += dw
    k, t = nomoto_parameters(u)
    inv_t = 1.0 / t
    hh = 0.5 * dt
    dm = 0.5 * (d0 + d1)
    # T r' + r = K delta(t), delta linear in the step (RK4); psi' = r
    ra = (k * d0 - r) * inv_t
    rb = (k * dm - (r + hh * ra)) * inv_t
    rc = (k * dm - (r + hh * rb)) * inv_t
    rd = (k * d1 - (r + dt * rc)) * inv_t
    w = dt / 6.0
    r1 = r + w * (ra + 2.0 * (rb + rc) + rd)
    psi1 = psi + w * (r + 2.0 * ((r + hh * ra) + (r + hh * rb)) + (r + dt * rc))
    # speed: first-order lag, exact
    u_ss = U_NOM * rpm / RPM_AT_U_NOM  # steady_speed(rpm)
    u1 = u_ss + (u - u_ss) * math.exp(-dt / SPEED_TIME_CONSTANT)
    # ground track: speed and heading at the step's midpoint
    um = 0.5 * (u + u1)
    pm = psi + hh * r + dt * dt * ra / 8.0
    dn = dt * (um * math.cos(pm) + cn)
    de = dt * (um * math.sin(pm) + ce)
    s[0] = u1
    s[2] = r1
    s[5] = psi1
    s[3] += dn
    s[4] += de
    if move:
        lat, lon = geo_advance(pos[0], pos[1], dn, de)
        pos[0] = lat
        pos[1] = lon


@njit
def run_fixed(s: np.ndarray, h: float, steps: int, delta: float, rpm: float) -> None:
    """`steps` steps at a fixed rudder angle and shaft order, no loads, no WGS-84 (benches, checks)."""
    pos = np.zeros(2)
    for _ in range(steps):
        _nomoto_step(s, pos, False, h, delta, delta, 0.0, 0.0, 0.0, rpm)


class NomotoShip(ShipStep):
    """The paper's plant with ``step(dt, rudder_order, rpm_order, loads)``, same shape as ContainerShip.

    State: [u v r x y psi p phi delta n] like the container ship (v = p = phi = 0 always).
    """

    model = "paper"
    length = L_PAPER
    mass = MASS_PAPER

    def __init__(
        self,
        speed: float = U_NOM,
        rpm: float | None = None,
        heading: float = 0.0,
        gear: str | GearProfile | SteeringGear = "paper",
    ) -> None:
        if rpm is not None:
            speed = steady_speed(check_finite("rpm", rpm))
        speed = check_finite("speed", speed)
        if speed <= 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        rpm = rpm_for_speed(speed)
        self.gear = gear if isinstance(gear, SteeringGear) else SteeringGear(gear)
        self.engine = Engine(speed_table(), rpm)
        self.state = np.zeros(10)
        self.state[0] = speed
        self.state[5] = check_finite("heading", heading)
        self.state[8] = self.gear.angle
        self.state[9] = rpm
        self.t = 0.0


    def advance(self, dt: float, loads: Loads = NO_LOADS, pos: np.ndarray | None = None) -> np.ndarray:
        """`step` without order handling or checks of dt (the caller has validated dt once)."""
        s = self.state
        d0 = self.gear.angle
        d1 = self.gear.step(dt)
        move = pos is not None
        _nomoto_step(
            s,
            pos if move else _NO_POS,
            move,
            dt,
            d0,
            d1,
            loads.fn,
            loads.current_n,
            loads.current_e,
            self.engine.rpm_order,
        )
        self.t += dt
        return s

    @property
    def u(self) -> float:
        return float(self.state[0])

    @property
    def r(self) -> float:
        return float(self.state[2])

    @property
    def speed(self) -> float:
        return float(self.state[0])

    @property
    def heading(self) -> float:
        return float(self.state[5]) % (2.0 * math.pi)

    @property
    def rpm(self) -> float:
        return float(self.state[9])
