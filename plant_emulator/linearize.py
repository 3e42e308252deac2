"""Numerical linearisation of the container ship to Nomoto models.

At a speed U: the shaft speed n that holds U in steady straight running (u = U, v = r = p = phi = delta = 0)
is solved on the model; about that state the sway, yaw and roll equations are linearised by central
differences (surge decouples exactly to first order at this symmetric point: X is even in v, r, phi, delta):

    d/dt [v r p phi]^T = A [v r p phi]^T + B delta       (the paper's eq. 11, with the roll this ship has)

From r/delta(s) = b(s)/a(s):

* K = b(0)/a(0) (1/s), and the first-order equivalent time constant T = a1/a0 - b1/b0 = sum of the pole time
  constants minus the sum of the zero time constants (the generalisation of T = T1 + T2 - T3, eqs. 13-15; it
  matches the low-frequency phase lag of the full transfer function);
* a second-order reduction K(1 + T3 s)/((1 + T1 s)(1 + T2 s)): T1, T2 the two slowest real poles (sway-yaw),
  T3 = T1 + T2 - T so that K and T are preserved (the roll pair is left out);
* for comparison with Lcontainer's 2-DOF columns: the sway-yaw model with roll frozen (K_2dof, T_2dof,
  T1_2dof, T2_2dof, T3_2dof), built from the force derivatives with the 2x2 mass matrix.

Positive rudder to starboard gives K > 0 (no sign conversion: MSS and the project agree).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal

from . import container as c
from .container import derivatives, rpm_for_speed

# perturbations (SI) for v, r, p, phi, delta
_EPS = (1e-4, 1e-6, 1e-6, 1e-5, 1e-5)


@dataclass
class NomotoFit:
    speed: float
    rpm: float
    K: float
    T: float
    T1: float
    T2: float
    T3: float
    K_prime: float
    T_prime: float
    K_2dof: float
    T_2dof: float
    T1_2dof: float
    T2_2dof: float
    T3_2dof: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _accels(speed: float, rpm: float, z: np.ndarray, delta: float) -> np.ndarray:
    out = derivatives(speed, z[0], z[1], 0.0, z[2], z[3], delta, rpm, rpm / 60.0, 0.0, 0.0, 0.0, 0.0)
    return np.array([out[1], out[2], out[6], out[7]])


def state_space(speed: float, rpm: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, rpm) of the sway-yaw-roll model about steady straight running at `speed` m/s."""
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be finite and > 0, got {speed!r}")
    if rpm is None:
        rpm = rpm_for_speed(speed)
    z0 = np.zeros(4)
    A = np.zeros((4, 4))
    for j in range(4):
        dz = np.zeros(4)
        dz[j] = _EPS[j]
        A[:, j] = (_accels(speed, rpm, z0 + dz, 0.0) - _accels(speed, rpm, z0 - dz, 0.0)) / (2 * _EPS[j])
    e = _EPS[4]
    B = (_accels(speed, rpm, z0, e) - _accels(speed, rpm, z0, -e)) / (2 * e)
    return A, B.reshape(4, 1), rpm


def _tf(A: np.ndarray, B: np.ndarray, out: int) -> tuple[np.ndarray, np.ndarray]:
    C = np.zeros((1, A.shape[0]))
    C[0, out] = 1.0
    num, den = signal.ss2tf(A, B, C, np.zeros((1, 1)))
    num = np.trim_zeros(np.where(np.abs(num[0]) < 1e-14 * np.max(np.abs(num[0])), 0.0, num[0]), "f")
    return num, den


def _nomoto(A: np.ndarray, B: np.ndarray, out: int) -> tuple[float, float, float, float, float]:
    """K, T (first-order equivalent) and T1, T2, T3 of the second-order reduction, for output `out`."""
    num, den = _tf(A, B, out)
    K = num[-1] / den[-1]
    T = den[-2] / den[-1] - (num[-2] / num[-1] if num.size > 1 else 0.0)
    poles = np.linalg.eigvals(A)
    real = sorted((-1.0 / p.real for p in poles if abs(p.imag) < 1e-12 and p.real < 0), reverse=True)
    if len(real) >= 2:
        T1, T2 = real[0], real[1]
    else:  # pragma: no cover - not seen for this ship
        T1, T2 = T, 0.0
    T3 = T1 + T2 - T
    return float(K), float(T), float(T1), float(T2), float(T3)


def sway_yaw(A: np.ndarray, B: np.ndarray, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The 2-DOF sway-yaw model with roll frozen (p = phi = 0, no roll equation), same derivatives."""
    U2 = speed * speed
    # accelerations -> nondimensional accelerations (a_v, a_p, a_r) -> forces [Y, K, N] = M a
    scale = np.diag([c.L / U2, c.L**2 / U2, c.L**2 / U2])  # rows v, p, r
    M3 = np.array([[c.M22, c.M32, c.M42], [c.M32, c.M33, 0.0], [c.M42, 0.0, c.M44]])
    rows = [0, 2, 1]  # v, p, r rows of A (state order v r p phi)
    F = M3 @ scale @ np.hstack([A, B])[rows, :]  # force derivatives, rows Y K N
    M2 = np.array([[c.M22, c.M42], [c.M42, c.M44]])
    acc = np.linalg.solve(M2, F[[0, 2], :])  # nondim a_v, a_r
    acc = np.diag([U2 / c.L, U2 / c.L**2]) @ acc
    A2 = acc[:, [0, 1]]
    B2 = acc[:, [4]]
    return A2, B2


def linearize(speed: float) -> NomotoFit:
    A, B, rpm = state_space(speed)
    K, T, T1, T2, T3 = _nomoto(A, B, 1)
    A2, B2 = sway_yaw(A, B, speed)
    K2, Tq, T12, T22, T32 = _nomoto(A2, B2, 1)
    return NomotoFit(
        speed=speed,
        rpm=rpm,
        K=K,
        T=T,
        T1=T1,
        T2=T2,
        T3=T3,
        K_prime=K * c.L / speed,
        T_prime=T * speed / c.L,
        K_2dof=K2,
        T_2dof=Tq,
        T1_2dof=T12,
        T2_2dof=T22,
        T3_2dof=T32,
    )


def steady_yaw_rate(speed: float, rudder: float, duration: float = 3000.0, h: float = 0.1) -> float:
    """The nonlinear model's yaw rate `duration` s after a rudder step (shaft at the straight-running rpm)."""
    rpm = rpm_for_speed(speed)
    s = np.zeros(10)
    s[c.IU] = speed
    s[c.IN] = rpm
    c.run_fixed(s, h, int(round(duration / h)), rudder, rpm / 60.0)
    return float(s[c.IR])


def bank_toml(fits: list[NomotoFit], u_nom: float = 7.0) -> str:
    """The firmware's `linearized` bank file (TOML)."""
    lines = [
        "# Nomoto bank from the numerical linearisation of the Son & Nomoto container ship",
        "# (ship-plant linearize --bank-toml). K in 1/s, T in s; positive rudder = bow to starboard.",
        'name = "linearized"',
        f"u_nom = {u_nom!r}",
        'sign = "starboard-positive"',
    ]
    for f in fits:
        lines += [
            "",
            "[[points]]",
            f"speed_ratio = {round(f.speed / u_nom, 9)!r}",
            f"speed = {f.speed!r}",
            f"K = {f.K!r}   # 1/s",
            f"T = {f.T!r}   # s",
            f"rpm = {f.rpm!r}",
            f"T1 = {f.T1!r}",
            f"T2 = {f.T2!r}",
            f"T3 = {f.T3!r}",
        ]
    return "\n".join(lines) + "\n"
