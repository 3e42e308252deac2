"""IMC design of the paper (Hammoud, section 3): PID gains of eqs. 29-33 and the controller C(s) of eq. 28.

For the Nomoto model K / (s (1 + T s)) and the filter F(s) = (3 beta s + 1) / (1 + beta s)^3 (eq. 27):

    C(s) = (3 beta T s^2 + (3 beta + T) s + 1) / (beta^3 K s^2 + 3 beta^2 K s)               (28)
         = Kp + Ki / s + Kd s / (1 + gamma s)                                                   (29)
    Ki = 1 / (3 beta^2 K)                                                                       (30)
    Kp = (8 beta / 3 + T) / (3 beta^2 K)                                                        (31)
    Kd = (8 beta T / 3 - 8 beta^2 / 9) / (3 beta^2 K)                                           (32)
    gamma = beta / 3                                                                            (33)

Sign-agnostic: with the paper's K < 0 the gains come out negative (the paper's Table 1); with the
starboard-positive K > 0 they are positive (Kd is negative when T < beta / 3).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PidGains:
    K: float
    T: float
    beta: float
    Kp: float
    Ki: float
    Kd: float
    gamma: float


def imc_gains(K: float, T: float, beta: float) -> PidGains:
    """Eqs. 30-33."""
    if K == 0.0 or beta <= 0.0 or T <= 0.0:
        raise ValueError(f"IMC design needs K != 0, T > 0, beta > 0 (K={K}, T={T}, beta={beta})")
    den = 3.0 * beta * beta * K
    return PidGains(
        K=K,
        T=T,
        beta=beta,
        Kp=(8.0 * beta / 3.0 + T) / den,
        Ki=1.0 / den,
        Kd=(8.0 * beta * T / 3.0 - 8.0 * beta * beta / 9.0) / den,
        gamma=beta / 3.0,
    )


def controller_tf(K: float, T: float, beta: float) -> tuple[list[float], list[float]]:
    """C(s) of eq. 28 as (num, den) polynomials in s (highest power first)."""
    return [3.0 * beta * T, 3.0 * beta + T, 1.0], [beta**3 * K, 3.0 * beta**2 * K, 0.0]


def pid_tf(g: PidGains) -> tuple[list[float], list[float]]:
    """The PID form (29) as (num, den): ((Kd + Kp g) s^2 + (Kp + Ki g) s + Ki) / (g s^2 + s)."""
    return [g.Kd + g.Kp * g.gamma, g.Kp + g.Ki * g.gamma, g.Ki], [g.gamma, 1.0, 0.0]


def plant_tf(K: float, T: float) -> tuple[list[float], list[float]]:
    """Nomoto heading model K / (s (1 + T s))."""
    return [K], [T, 1.0, 0.0]
