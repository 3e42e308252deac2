"""Straight transcriptions of the plant's models, in plain Python on lists: the reference the tests compare
the compiled kernels with (`container.derivatives`, `container.ContainerShip`) and the baseline of
``bench/bench_plant.py``.

* `container(x, ui)`: a line-by-line transcription of MSS ``container.m`` (with the corrected
  u_P = u*(...) inflow, its own rudder and shaft dynamics inside the derivative, constants defined in the
  function as the MATLAB file does).
* `nomoto(x, ui)`: the same kind of transcription of the paper's first-order Nomoto plant with a
  rate-limited rudder.
* `rk4(f, x, ui, h)`: a textbook RK4 step.

Deliberately unoptimised and independent of the package's kernels: not used by the plant itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable

Derivatives = Callable[[list[float], list[float]], list[float]]


def container(x: list[float], ui: list[float]) -> list[float]:
    """xdot = container(x, ui): x = [u v r x y psi p phi delta n], ui = [delta_c (rad), n_c (rpm)]."""
    L = 175
    U = math.sqrt(x[0] ** 2 + x[1] ** 2)
    if U <= 0:
        raise ValueError("The ship must have speed greater than zero")
    if x[9] <= 0:
        raise ValueError("The propeller rpm must be greater than zero")
    delta_max = 10
    Ddelta_max = 5
    n_max = 160
    delta_c = ui[0]
    n_c = ui[1] / 60 * L / U
    u = x[0] / U
    v = x[1] / U
    p = x[6] * L / U
    r = x[2] * L / U
    phi = x[7]
    psi = x[5]
    delta = x[8]
    n = x[9] / 60 * L / U
    m = 0.00792
    mx = 0.000238
    my = 0.007049
    Ix = 0.0000176
    alphay = 0.05
    lx = 0.0313
    ly = 0.0313
    Iz = 0.000456
    Jx = 0.0000034
    Jz = 0.000419
    g = 9.81
    nabla = 21222
    AR = 33.0376
    Delta = 1.8219
    D = 6.533
    GM = 0.3 / L
    rho = 1025
    t = 0.175
    W = rho * g * nabla / (rho * L**2 * U**2 / 2)
    Xuu = -0.0004226
    Xvr = -0.00311
    Xrr = 0.00020
    Xphiphi = -0.00020
    Xvv = -0.00386
    Kv = 0.0003026
    Kr = -0.000063
    Kp = -0.0000075
    Kphi = -0.000021
    Kvvv = 0.002843
    Krrr = -0.0000462
    Kvvr = -0.000588
    Kvrr = 0.0010565
    Kvvphi = -0.0012012
    Kvphiphi = -0.0000793
    Krrphi = -0.000243
    Krphiphi = 0.00003569
    Yv = -0.0116
    Yr = 0.00242
    Yp = 0
    Yphi = -0.000063
    Yvvv = -0.109
    Yrrr = 0.00177
    Yvvr = 0.0214
    Yvrr = -0.0405
    Yvvphi = 0.04605
    Yvphiphi = 0.00304
    Yrrphi = 0.009325
    Yrphiphi = -0.001368
    Nv = -0.0038545
    Nr = -0.00222
    Np = 0.000213
    Nphi = -0.0001424
    Nvvv = 0.001492
    Nrrr = -0.00229
    Nvvr = -0.0424
    Nvrr = 0.00156
    Nvvphi = -0.019058
    Nvphiphi = -0.0053766
    Nrrphi = -0.0038592
    Nrphiphi = 0.0024195
    kk = 0.631
    epsilon = 0.921
    xR = -0.5
    wp = 0.184
    tau = 1.09
    xp = -0.526
    cpv = 0.0
    cpr = 0.0
    ga = 0.088
    cRr = -0.156
    cRrrr = -0.275
    cRrrv = 1.96
    cRX = 0.71
    aH = 0.237
    zR = 0.033
    xH = -0.48
    m11 = m + mx
    m22 = m + my
    m32 = -my * ly
    m42 = my * alphay
    m33 = Ix + Jx
    m44 = Iz + Jz
    if abs(delta_c) >= delta_max * math.pi / 180:
        delta_c = math.copysign(delta_max * math.pi / 180, delta_c)
    delta_dot = delta_c - delta
    if abs(delta_dot) >= Ddelta_max * math.pi / 180:
        delta_dot = math.copysign(Ddelta_max * math.pi / 180, delta_dot)
    n_c = n_c * U / L
    n = n * U / L
    if abs(n_c) >= n_max / 60:
        n_c = math.copysign(n_max / 60, n_c)
    if n > 0.3:
        Tm = 5.65 / n
    else:
        Tm = 18.83
    n_dot = 1 / Tm * (n_c - n) * 60
    vR = ga * v + cRr * r + cRrrr * r**3 + cRrrv * r**2 * v
    uP = u * ((1 - wp) + tau * ((v + xp * r) ** 2 + cpv * v + cpr * r))
    J = uP * U / (n * D)
    KT = 0.527 - 0.455 * J
    uR = uP * epsilon * math.sqrt(1 + 8 * kk * KT / (math.pi * J**2))
    alphaR = delta + math.atan(vR / uR)
    FN = -((6.13 * Delta) / (Delta + 2.25)) * (AR / L**2) * (uR**2 + vR**2) * math.sin(alphaR)
    T = 2 * rho * D**4 / (U**2 * L**2 * rho) * KT * n * abs(n)
    X = (
        Xuu * u**2
        + (1 - t) * T
        + Xvr * v * r
        + Xvv * v**2
        + Xrr * r**2
        + Xphiphi * phi**2
        + cRX * FN * math.sin(delta)
        + (m + my) * v * r
    )
    Y = (
        Yv * v
        + Yr * r
        + Yp * p
        + Yphi * phi
        + Yvvv * v**3
        + Yrrr * r**3
        + Yvvr * v**2 * r
        + Yvrr * v * r**2
        + Yvvphi * v**2 * phi
        + Yvphiphi * v * phi**2
        + Yrrphi * r**2 * phi
        + Yrphiphi * r * phi**2
        + (1 + aH) * FN * math.cos(delta)
        - (m + mx) * u * r
    )
    K = (
        Kv * v
        + Kr * r
        + Kp * p
        + Kphi * phi
        + Kvvv * v**3
        + Krrr * r**3
        + Kvvr * v**2 * r
        + Kvrr * v * r**2
        + Kvvphi * v**2 * phi
        + Kvphiphi * v * phi**2
        + Krrphi * r**2 * phi
        + Krphiphi * r * phi**2
        - (1 + aH) * zR * FN * math.cos(delta)
        + mx * lx * u * r
        - W * GM * phi
    )
    N = (
        Nv * v
        + Nr * r
        + Np * p
        + Nphi * phi
        + Nvvv * v**3
        + Nrrr * r**3
        + Nvvr * v**2 * r
        + Nvrr * v * r**2
        + Nvvphi * v**2 * phi
        + Nvphiphi * v * phi**2
        + Nrrphi * r**2 * phi
        + Nrphiphi * r * phi**2
        + (xR + aH * xH) * FN * math.cos(delta)
    )
    detM = m22 * m33 * m44 - m32**2 * m44 - m42**2 * m33
    return [
        X * (U**2 / L) / m11,
        -((-m33 * m44 * Y + m32 * m44 * K + m42 * m33 * N) / detM) * (U**2 / L),
        ((-m42 * m33 * Y + m32 * m42 * K + N * m22 * m33 - N * m32**2) / detM) * (U**2 / L**2),
        (math.cos(psi) * u - math.sin(psi) * math.cos(phi) * v) * U,
        (math.sin(psi) * u + math.cos(psi) * math.cos(phi) * v) * U,
        math.cos(phi) * r * (U / L),
        ((-m32 * m44 * Y + K * m22 * m44 - K * m42**2 + m32 * m42 * N) / detM) * (U**2 / L**2),
        p * (U / L),
        delta_dot,
        n_dot,
    ]


def rk4(f: Derivatives, x: list[float], ui: list[float], h: float) -> list[float]:
    """One textbook RK4 step on lists."""
    k1 = f(x, ui)
    k2 = f([xi + h / 2 * ki for xi, ki in zip(x, k1, strict=True)], ui)
    k3 = f([xi + h / 2 * ki for xi, ki in zip(x, k2, strict=True)], ui)
    k4 = f([xi + h * ki for xi, ki in zip(x, k3, strict=True)], ui)
    return [xi + h / 6 * (a + 2 * b + 2 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)]


def nomoto(x: list[float], ui: list[float]) -> list[float]:
    """Paper plant: x = [r psi delta xN yE], ui = [delta_c, U]; K, T interpolated from Table 1 each call."""
    U_nom = 12.75
    speeds = [0.5 * U_nom, 0.8 * U_nom, 1.2 * U_nom, 1.5 * U_nom]
    Ks = [0.0129, 0.0254, 0.0553, 0.1046]
    Ts = [6.6299, 12.1056, 20.7414, 33.2830]
    U = ui[1]
    if U <= speeds[0]:
        K, T = Ks[0], Ts[0]
    elif U >= speeds[-1]:
        K, T = Ks[-1], Ts[-1]
    else:
        i = 0
        while U > speeds[i + 1]:
            i += 1
        w = (U - speeds[i]) / (speeds[i + 1] - speeds[i])
        K = Ks[i] + w * (Ks[i + 1] - Ks[i])
        T = Ts[i] + w * (Ts[i + 1] - Ts[i])
    delta_c = max(-math.radians(35), min(math.radians(35), ui[0]))
    e = delta_c - x[2]
    rate = math.radians(2.5)
    delta_dot = max(-rate, min(rate, e / 0.1))
    return [(K * x[2] - x[0]) / T, x[0], delta_dot, U * math.cos(x[1]), U * math.sin(x[1])]
