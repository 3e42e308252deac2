"""Discretisation of the IMC-PID at the task period Ts (0.02..1 s) into difference equations.

Method (per term of the parallel form, eq. 29):

* P: Kp e[k].
* I: trapezoidal (Tustin) integrator, I[k] = I[k-1] + (Ki Ts / 2)(e[k] + e[k-1]): no phase error at all, and
  an explicit state that can be frozen and clamped (anti-windup, bumpless transfer).
* D: Tustin of Kd s / (1 + gamma s): ed[k] = a ed[k-1] + b (e[k] - e[k-1]), a = (2 gamma - Ts)/(2 gamma + Ts),
  b = 2 / (2 gamma + Ts), D = Kd ed (no prewarping: the corner 1/gamma is far below Nyquist).
* Setpoint prefilter P(s) = (1 + beta s)/(1 + 3 beta s) = c + (1 - c)/(1 + 3 beta s), c = 1/3: step
  invariant (exact for a piecewise-constant input), x[k] = x[k-1] + alpha (r[k] - x[k-1]),
  alpha = 1 - exp(-Ts / (3 beta)), setpoint = x + c (r - x). P cancels the zero (3 beta s + 1) of the
  closed loop F(s) and puts one at beta s + 1: r -> heading is 1/(1 + beta s)^2 on the nominal model,
  critically damped (no overshoot for any monotone r).

The check against the continuous C(s) (eq. 28) uses scipy.signal.freqs and the discrete response of the same
three terms: within 1 dB and 5 degrees from 1e-4 rad/s up to a tenth of the Nyquist frequency (0.1 pi / Ts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .imc import PidGains, controller_tf

TS_MIN = 0.02
TS_MAX = 1.0
PREFILTER_ZERO = 1.0  # prefilter zero time constant, in units of beta: P(s) = (1 + beta s)/(1 + 3 beta s)
CAP_FRACTION = 0.5  # a turn may use this fraction of the rudder limit at steady rate (turning capability)
FINE_PER_RAD = 4096.0 / 1e-4  # fine units per radian


@dataclass(frozen=True)
class DiscretePid:
    """Float coefficients of one working point at Ts (what the core's tables quantise)."""

    ts: float
    kp: float  # dimensionless
    ki: float  # Ki * Ts / 2 per tick
    kd: float  # s
    a: float  # derivative filter pole
    b: float  # derivative filter gain, 1/s
    alpha: float  # prefilter gain per tick
    pz: float  # prefilter zero: setpoint = x + pz (r - x)
    cap: float  # fine units of heading per tick per 0.0001 rad of rudder limit
    K: float  # starboard-positive, 1/s (for reference)


def check_ts(ts: float) -> None:
    if not (TS_MIN <= ts <= TS_MAX):
        raise ValueError(f"task period Ts must be {TS_MIN}..{TS_MAX} s, not {ts}")


def discretise(g: PidGains, ts: float, prefilter_tau: float | None = None) -> DiscretePid:
    check_ts(ts)
    tau = 3.0 * g.beta if prefilter_tau is None else prefilter_tau
    den = 2.0 * g.gamma + ts
    return DiscretePid(
        ts=ts,
        kp=g.Kp,
        ki=g.Ki * ts / 2.0,
        kd=g.Kd,
        a=(2.0 * g.gamma - ts) / den,
        b=2.0 / den,
        alpha=1.0 - math.exp(-ts / tau),
        pz=PREFILTER_ZERO * g.beta / tau,
        cap=CAP_FRACTION * abs(g.K) * ts * 1e-4 * FINE_PER_RAD,
        K=g.K,
    )


def discrete_response(d: DiscretePid, w: np.ndarray) -> np.ndarray:
    """Frequency response of the difference equations at angular frequencies w (rad/s)."""
    z = np.exp(1j * w * d.ts)
    zi = 1.0 / z
    return d.kp + d.ki * (1.0 + zi) / (1.0 - zi) + d.kd * d.b * (1.0 - zi) / (1.0 - d.a * zi)


def continuous_response(g: PidGains, w: np.ndarray) -> np.ndarray:
    from scipy import signal  # only for this check: scipy.signal is most of a stand run's start-up imports

    num, den = controller_tf(g.K, g.T, g.beta)
    _, h = signal.freqs(num, den, worN=w)
    return np.asarray(h)


def check_against_continuous(g: PidGains, ts: float, n: int = 400) -> dict[str, float]:
    """Largest magnitude (dB) and phase (deg) error of the discrete controller vs C(s), up to 0.1 Nyquist."""
    d = discretise(g, ts)
    w_hi = 0.1 * math.pi / ts
    w = np.logspace(-4, math.log10(w_hi), n)
    hc = continuous_response(g, w)
    hd = discrete_response(d, w)
    mag = 20.0 * np.log10(np.abs(hd) / np.abs(hc))
    ph = np.degrees(np.angle(hd / hc))
    return {
        "ts": ts,
        "w_max": w_hi,
        "max_mag_err_db": float(np.max(np.abs(mag))),
        "max_phase_err_deg": float(np.max(np.abs(ph))),
    }
