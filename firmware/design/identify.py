"""`autopilot identify`'s models: Nomoto K and T of the ship from its sea-trial measurements, and a bank.

The measurements (`Series`) come from the logs alone, read by `firmware/identify.py` (the bus side: candump
logs decoded with the project's one codec). Design side: floats, numpy and scipy; no bus, nothing from
``plant_emulator`` (the house rule; import-linter checks it).

Per log (one speed):

* the windows: the PRBS phase (from the TRIAL mode's start, ``TRIAL_BITS * TRIAL_HOLD_S``) and the relay
  after it (to the end phase); a log without a TRIAL status is taken whole as one excitation window;
* checks before any number (`IdentifyError`, a clear message): the four PGNs present, the heading not lost
  (no gap over ``MAX_GAP_S``), the speed steady (``MAX_SPEED_SPREAD``), the rudder excited (a spread of
  ``MIN_RUDDER_STD_DEG`` and ``MIN_REVERSALS`` reversals), the yaw response above the noise;
* first-order Nomoto ``T r' + r = K (delta - delta0)`` by output error on the heading (the rate simulated
  from the measured rudder, zero-order hold, integrated; free initial heading and rate; ``delta0`` the rudder
  that keeps the ship straight: the weather helm), 95 % confidence intervals from the Jacobian with the
  residuals' correlation time (an effective sample count), the RMS residual in degrees;
* second-order ``K (1 + T3 s) / ((1 + T1 s)(1 + T2 s))`` from the same data, kept when it fits better (RMS
  residual at least ``BETTER`` lower): then K and the equivalent T = T1 + T2 - T3 are the point's K, T;
* the large-amplitude gain: K of the first-order model over the relay (T and delta0 held at the small-signal
  values): the turn rate the 10 deg of the relay really give, for the turn planner (``K_turn``).

`bank_toml(points, u_nom)`: a bank file `autopilot design`, `stand run --bank` and `autopilot export-c`
take (the `firmware.design.banks` format; T1, T2, T3, offset_deg and K_turn as extra keys).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from firmware.core import io as cio
from firmware.core import trial as ctr

PGN_HEADING, PGN_ROT, PGN_RUDDER, PGN_STW = 127250, 127251, 127245, 128259  # what each series comes from
PGN_WIND = 130306  # the wind instrument's apparent wind (where the bus carries it)
PGN_COGSOG = 129026  # the GNSS's course and speed over ground (the true wind from the apparent)
DT = 0.5  # s: the fit's grid (the measurements interpolated onto it; the model's zero-order hold)
MAX_GAP_S = 2.0  # a heading or rate gap longer than this in the window: "heading lost"
MAX_SPEED_SPREAD = 0.05  # (max - min) / mean of the speed over the PRBS window
MIN_RUDDER_STD_DEG = 0.2
MIN_REVERSALS = 4
MIN_WINDOW_S = 120.0
MIN_SNR = 3.0  # the heading's swing over the fit's residual
BETTER = 0.15  # the second-order model is kept when its RMS residual is this much (15 %) lower


class IdentifyError(ValueError):
    """A log that cannot identify a model (the message says why)."""


@dataclass
class Series:
    """The decoded measurements of one log (time stamps in s, SI values)."""

    source: str
    heading: list[tuple[float, float]] = field(default_factory=list)  # rad, true
    rot: list[tuple[float, float]] = field(default_factory=list)  # rad/s
    rudder: list[tuple[float, float]] = field(default_factory=list)  # rad, + starboard
    stw: list[tuple[float, float]] = field(default_factory=list)  # m/s
    mode: list[tuple[float, int]] = field(default_factory=list)  # the autopilot's 65300 mode
    # the apparent wind (130306): (t, speed m/s, angle off the bow rad, + = from starboard)
    wind: list[tuple[float, float, float]] = field(default_factory=list)
    cogsog: list[tuple[float, float, float]] = field(default_factory=list)  # (t, COG rad true, SOG m/s)


@dataclass
class Fit:
    order: int
    K: float
    T: float  # first order: T; second order: T1 + T2 - T3
    offset: float  # rad
    K_ci: tuple[float, float]
    T_ci: tuple[float, float]
    rms_deg: float
    T1: float | None = None
    T2: float | None = None
    T3: float | None = None
    params: tuple[float, ...] = ()
    # the nonlinear (Norrbin / Bech) second order: T1 T2 r'' + (T1 + T2) r' + r + alpha r^3 = K (d + T3 d'),
    # d = rudder - offset; K, T (and T1, T2, T3) are then its small-signal model (the alpha -> 0 limit)
    alpha: float | None = None  # s^2/rad^2
    alpha_ci: tuple[float, float] | None = None
    # the weather model (`fit_weather`): the wind's weathervane stiffness (1/s: -c (psi - psi0) beside the
    # cubic) and the slowly varying yaw disturbance's knots (rudder-equivalent, a random walk)
    stiffness: float | None = None
    stiffness_ci: tuple[float, float] | None = None
    bias_knots: int = 0

    @property
    def nonlinear(self) -> bool:
        return self.alpha is not None


@dataclass
class Point:
    source: str
    speed: float
    first: Fit
    second: Fit | None
    best: Fit
    K_turn: float | None = None
    turn_amplitude_deg: float | None = None
    turn_rms_deg: float | None = None
    window: tuple[float, float] = (0.0, 0.0)
    t: Any = None  # the grid and the measured / predicted signals, for the plots
    signals: dict[str, Any] = field(default_factory=dict)
    bound: Bound | None = None  # the Cramer-Rao bound of K and T for this log (`cramer_rao`)
    wind: bool = False  # the log had the wind instrument (130306) and the GNSS course and speed
    amplitude_deg: float = 0.0  # the PRBS's rudder amplitude as the log shows it
    linear: Fit | None = None  # the linear second order, where the nonlinear one is the point's best

    @property
    def alpha(self) -> float | None:
        return self.best.alpha

    def as_json(self) -> dict[str, Any]:
        b = self.best
        out: dict[str, Any] = {"speed": round(self.speed, 4), "K": b.K, "T": b.T, "K_ci": list(b.K_ci),
                               "T_ci": list(b.T_ci), "offset_deg": math.degrees(b.offset),
                               "fit_rms_deg": b.rms_deg, "model": _model_name(b),
                               "amplitude_deg": self.amplitude_deg}
        if b.alpha is not None:
            out["alpha"] = b.alpha  # s^2/rad^2: r + alpha r^3 = K (d - offset) in steady turning
            out["alpha_ci"] = list(b.alpha_ci) if b.alpha_ci is not None else None
        if b.stiffness is not None:  # the weather model: the wind's weathervane stiffness, 1/s
            out["stiffness"] = b.stiffness
            out["stiffness_ci"] = list(b.stiffness_ci) if b.stiffness_ci is not None else None
            out["disturbance_knots"] = b.bias_knots
        if self.bound is not None:
            out["crb_K_pct"] = self.bound.K_pct
            out["crb_T_pct"] = self.bound.T_pct
        if self.K_turn is not None:
            out["K_turn"] = self.K_turn
        return out


def _model_name(b: Fit) -> str:
    if b.order == 1:
        return "1st"
    if b.stiffness is not None:
        return "2nd+cubic+weather"
    return "2nd+cubic" if b.nonlinear else "2nd"


# ---- windows and checks ----------------------------------------------------------------------------------

def trial_windows(s: Series) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """(PRBS window, relay window or None) from the autopilot's TRIAL status; the whole log without one."""
    start = end = None
    for t, m in s.mode:
        if m == cio.MODE_TRIAL and start is None:
            start = t
        elif start is not None and m != cio.MODE_TRIAL:
            end = t
            break
    if start is None:
        if not s.heading:
            raise IdentifyError(f"{s.source}: no heading (127250) in the log")
        return (s.heading[0][0], s.heading[-1][0]), None
    if end is None:
        end = s.mode[-1][0]
    prbs_end = min(end, start + ctr.TRIAL_BITS * ctr.TRIAL_HOLD_S)
    relay = None
    relay_end = end - ctr.TRIAL_END_S
    if relay_end - prbs_end > 20.0:
        relay = (prbs_end, relay_end)
    return (start, prbs_end), relay


def _arr(pairs: Sequence[tuple[float, float]], t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([p for p in pairs if t0 - 1.0 <= p[0] <= t1 + 1.0], dtype=float).reshape(-1, 2)
    return a[:, 0], a[:, 1]


def _gap(ts: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """The longest gap between samples inside [t0, t1] and where it starts."""
    inside = np.concatenate(([t0], ts[(ts > t0) & (ts < t1)], [t1]))
    d = np.diff(inside)
    i = int(np.argmax(d)) if len(d) else 0
    return (float(d[i]) if len(d) else t1 - t0), float(inside[i])


@dataclass
class Window:
    t: np.ndarray  # s, from the window's start
    t0: float
    heading: np.ndarray  # rad, unwrapped
    rot: np.ndarray
    rudder: np.ndarray
    stw: np.ndarray
    heading_noise: float = 0.0  # rad: the heading sensor's own noise (1 sigma, from its raw samples)
    # the measured wind (130306, where the log has it), bin-averaged over each grid step: the wind's yaw
    # moment regressor V_a^2 sin(2 gamma_a) and its sway force regressor V_a^2 sin(gamma_a), m^2/s^2
    wind_n: np.ndarray | None = None
    wind_y: np.ndarray | None = None


def window(s: Series, t0: float, t1: float, what: str, min_s: float = MIN_WINDOW_S) -> Window:
    name = s.source
    for label, pairs, pgn in (("heading", s.heading, PGN_HEADING), ("rate of turn", s.rot, PGN_ROT),
                              ("rudder angle", s.rudder, PGN_RUDDER),
                              ("speed through water", s.stw, PGN_STW)):
        if not pairs:
            raise IdentifyError(f"{name}: no {label} ({pgn}) in the log: the trial needs every sensor on "
                                "NMEA 2000 (stand trials wires them so)")
    if t1 - t0 < min_s:
        raise IdentifyError(f"{name}: the {what} lasts {t1 - t0:.0f} s, less than {min_s:g} s: too "
                            "little excitation (the trial was cut short)")
    th, h = _arr(s.heading, t0, t1)
    tr, r = _arr(s.rot, t0, t1)
    td, d = _arr(s.rudder, t0, t1)
    tu, u = _arr(s.stw, t0, t1)
    for label, ts in (("heading", th), ("rate of turn", tr)):
        g, at = _gap(ts, t0, t1)
        if g > MAX_GAP_S:
            raise IdentifyError(f"{name}: heading lost: no {label} for {g:.1f} s from t = {at - t0:.0f} s "
                                f"of the {what}")
    g, at = _gap(td, t0, t1)
    if g > MAX_GAP_S:
        raise IdentifyError(f"{name}: no rudder angle for {g:.1f} s from t = {at - t0:.0f} s of the {what}")
    if len(tu) < 2:
        raise IdentifyError(f"{name}: too few speed readings (128259) in the {what}")
    grid = np.arange(t0, t1, DT)
    wind_n, wind_y = _wind_regressors(s, grid, t0, t1)
    hu = np.unwrap(h)
    # the sensor's noise: the second differences of its raw samples (at 10 Hz the ship's own motion adds
    # nothing to them; white noise of sigma gives 6 sigma^2)
    noise = math.sqrt(float(np.var(np.diff(hu, 2))) / 6.0) if len(hu) > 10 else 0.0
    return Window(grid - t0, t0, np.interp(grid, th, hu), np.interp(grid, tr, r), np.interp(grid, td, d),
                  np.interp(grid, tu, u), noise, wind_n, wind_y)


def _wind_regressors(s: Series, grid: np.ndarray, t0: float,
                     t1: float) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The wind's yaw moment and sway force regressors on the grid (m^2/s^2), or (None, None) when the log
    has no wind instrument (130306) or GNSS course and speed (129026), or either has a gap.

    The apparent wind the instrument measures holds the ship's own sway and yaw (it moves the masthead
    through the air): as a regressor it would be the ship's response again, not a disturbance. So the true
    wind first (the apparent wind turned to North by the heading, plus the ground velocity 129026: what a
    wind instrument's processor does), then the air past a ship that went straight along its heading at its
    speed through the water (the window's mean current and drift added): its V^2 sin(2 gamma) = 2 u v (the
    yaw moment's shape, `N = -q A_L L c_n sin 2 gamma`) and V^2 sin(gamma) = V v (the sway force's), each
    the mean of the instrument's samples in the grid step."""
    if len(s.wind) < 10 or len(s.cogsog) < 10:
        return None, None
    a = np.array([p for p in s.wind if t0 - 1.0 <= p[0] <= t1 + 1.0], dtype=float).reshape(-1, 3)
    g = np.array([p for p in s.cogsog if t0 - 3.0 <= p[0] <= t1 + 3.0], dtype=float).reshape(-1, 3)
    if len(a) < 10 or len(g) < 10 or _gap(a[:, 0], t0, t1)[0] > MAX_GAP_S or _gap(g[:, 0], t0, t1)[0] > 3.0:
        return None, None
    th, h = _arr(s.heading, t0 - 1.0, t1 + 1.0)
    tu, u = _arr(s.stw, t0 - 1.0, t1 + 1.0)
    if len(th) < 10 or len(tu) < 2:
        return None, None
    tw = a[:, 0]
    psi = np.interp(tw, th, np.unwrap(h))
    c, sn = np.cos(psi), np.sin(psi)
    vn = np.interp(tw, g[:, 0], g[:, 2] * np.cos(g[:, 1]))
    ve = np.interp(tw, g[:, 0], g[:, 2] * np.sin(g[:, 1]))
    stw = np.interp(tw, tu, u)
    # the air's velocity past the ship (body axes: it blows from the angle off the bow), to North / East
    ax, ay = -a[:, 1] * np.cos(a[:, 2]), -a[:, 1] * np.sin(a[:, 2])
    wn = ax * c - ay * sn + vn  # the true wind (the air over ground)
    we = ax * sn + ay * c + ve
    cn = float(np.mean(vn - stw * c))  # the current and the mean drift
    ce = float(np.mean(ve - stw * sn))
    rn, re = stw * c + cn - wn, stw * sn + ce - we  # a straight-going ship relative to the air
    ur, vr = rn * c + re * sn, -rn * sn + re * c
    out = []
    for x in (2.0 * ur * vr, np.hypot(ur, vr) * vr):
        cs = np.concatenate(([0.0], np.cumsum(x)))
        lo = np.searchsorted(tw, grid - 1e-9)
        hi = np.searchsorted(tw, grid + DT - 1e-9)
        n = hi - lo
        mean = np.where(n > 0, (cs[hi] - cs[lo]) / np.maximum(n, 1), np.nan)
        ok = np.isfinite(mean)
        out.append(np.interp(grid, grid[ok], mean[ok]))
    return out[0], out[1]


def check_excitation(w: Window, name: str, what: str) -> None:
    u = w.stw
    mean = float(np.mean(u))
    if mean < 0.3:
        raise IdentifyError(f"{name}: the ship is not under way in the {what} (speed {mean:.2f} m/s)")
    spread = float(np.max(u) - np.min(u)) / mean
    if spread > MAX_SPEED_SPREAD:
        raise IdentifyError(f"{name}: speed not steady in the {what}: {np.min(u):.2f} .. {np.max(u):.2f} m/s "
                            f"({100 * spread:.0f} %, at most {100 * MAX_SPEED_SPREAD:.0f} %)")
    d = w.rudder - float(np.mean(w.rudder))
    sd = math.degrees(float(np.std(d)))
    rev = int(np.sum(np.abs(np.diff(np.sign(d[np.abs(d) > 0.3 * np.std(d)]))) > 0)) if sd > 0 else 0
    if sd < MIN_RUDDER_STD_DEG or rev < MIN_REVERSALS:
        raise IdentifyError(f"{name}: too little excitation in the {what}: rudder spread {sd:.2f} deg, "
                            f"{rev} reversals (at least {MIN_RUDDER_STD_DEG:g} deg and {MIN_REVERSALS})")


# ---- models ----------------------------------------------------------------------------------------------

def _lfilter(b: np.ndarray, a: np.ndarray, x: np.ndarray, x_init: float) -> np.ndarray:
    from scipy.signal import lfilter, lfilter_zi

    zi = lfilter_zi(b, a) * x_init
    y, _ = lfilter(b, a, x, zi=zi)
    return np.asarray(y)


def _discrete(K: float, T1: float, T2: float | None = None, T3: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """delta -> r, zero-order hold at DT: first order K/(1 + T1 s), or K(1 + T3 s)/((1 + T1 s)(1 + T2 s))."""
    if T2 is None:
        a = math.exp(-DT / T1)
        return np.array([0.0, K * (1.0 - a)]), np.array([1.0, -a])
    from scipy.signal import cont2discrete

    num = [K * T3, K]
    den = [T1 * T2, T1 + T2, 1.0]
    bd, ad, _ = cont2discrete((num, den), DT, method="zoh")
    return np.ravel(bd), np.ravel(ad)


def _cubic_loop(ylin: np.ndarray, a1: float, a2: float, c1: float, c2: float, alpha: float,
                stiff: float, dt: float) -> np.ndarray:
    """r = ylin + P(q) (-alpha r^3 - stiff psi), P strictly proper (no direct term), psi the rate's
    trapezoidal integral from 0: one explicit pass."""
    n = len(ylin)
    r = np.empty(n)
    z1 = 0.0
    z2 = 0.0
    u1 = 0.0
    u2 = 0.0
    psi = 0.0
    rp = 0.0
    for k in range(n):
        z = -a1 * z1 - a2 * z2 + c1 * u1 + c2 * u2
        rk = ylin[k] + z
        r[k] = rk
        if k > 0:
            psi += 0.5 * (rk + rp) * dt
        rp = rk
        z2 = z1
        z1 = z
        u2 = u1
        u1 = -alpha * rk * rk * rk - stiff * psi
    return r


def _compiled_loop() -> Any:
    """`_cubic_loop` compiled by numba (a dependency of the project; cached where a cache is writable)."""
    try:
        from numba import njit
    except ImportError:  # pragma: no cover - numba is a dependency
        return _cubic_loop
    try:
        return njit(cache=True, nogil=True)(_cubic_loop)
    except RuntimeError:  # no writable cache directory
        return njit(cache=False, nogil=True)(_cubic_loop)


_LOOP: Any = None


def _poles(T1: float, T2: float) -> tuple[np.ndarray, np.ndarray]:
    """1 / ((1 + T1 s)(1 + T2 s)), zero-order hold at DT."""
    from scipy.signal import cont2discrete

    bd, ad, _ = cont2discrete(([1.0], [T1 * T2, T1 + T2, 1.0]), DT, method="zoh")
    return np.ravel(bd), np.ravel(ad)


def bias_track(n: int, knots: Sequence[float] | np.ndarray) -> np.ndarray:
    """The slowly varying yaw disturbance (rudder-equivalent, rad) on a grid of n steps: piecewise linear
    through 0 at the window's start and `knots` evenly spaced to its end (the random walk's values)."""
    m = len(knots)
    if m == 0:
        return np.zeros(n)
    tk = np.linspace(0.0, float(n - 1), m + 1)
    return np.interp(np.arange(n, dtype=float), tk, np.concatenate(([0.0], np.asarray(knots, dtype=float))))


def simulate(params: Sequence[float] | np.ndarray, order: int,
             rudder: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(heading, rate) of the model from the rudder: params (K, T[, T2, T3], offset, psi0, r0), or the
    nonlinear second order's (K, T1, T2, T3, alpha, offset, psi0, r0): the linear response plus the cubic
    term -alpha r^3 through the poles (held over a grid step); or the weather model's (K, T1, T2, T3, alpha,
    c, offset, psi0, r0, b_1 .. b_m): the same with the wind's weathervane stiffness -c (psi - psi0) beside
    the cubic (c in 1/s: the rate per radian off the trial's heading) and the slowly varying yaw disturbance
    `bias_track(b)` on the rudder (rad; `fit_weather`)."""
    global _LOOP
    alpha = 0.0
    stiff = 0.0
    bias: np.ndarray | None = None
    if order == 1:
        K, T, off, psi0, r0 = params
        b, a = _discrete(K, T)
    elif len(params) >= 9:
        K, T1, T2, T3, alpha, stiff, off, psi0, r0 = params[:9]
        b, a = _discrete(K, T1, T2, T3)
        bias = bias_track(len(rudder), params[9:])
    elif len(params) == 8:
        K, T1, T2, T3, alpha, off, psi0, r0 = params
        b, a = _discrete(K, T1, T2, T3)
    else:
        K, T1, T2, T3, off, psi0, r0 = params
        b, a = _discrete(K, T1, T2, T3)
    x = rudder - off
    if bias is not None:
        x = x - bias
    r = _lfilter(b, a, x, r0 / K)
    if alpha != 0.0 or stiff != 0.0:
        bp, ap = _poles(T1, T2)
        if _LOOP is None:
            _LOOP = _compiled_loop()
        r = np.asarray(_LOOP(np.ascontiguousarray(r, dtype=float), float(ap[1]), float(ap[2]), float(bp[1]),
                             float(bp[2]), float(alpha), float(stiff), DT))
        if not np.all(np.isfinite(r)):
            r = np.where(np.isfinite(r), r, 1e3)
    psi = psi0 + np.concatenate(([0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * DT)))
    return psi, r


def _neff(res: np.ndarray) -> float:
    """Effective number of independent residuals: N over the integrated autocorrelation (to its first
    zero)."""
    x = res - np.mean(res)
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    if ac[0] <= 0:
        return float(n)
    ac = ac / ac[0]
    neg = np.nonzero(ac <= 0)[0]
    m = int(neg[0]) if len(neg) else n
    tau = 1.0 + 2.0 * float(np.sum(ac[1:m]))
    return max(2.0, n / max(1.0, tau))


def _fit(w: Window, order: int, x0: Sequence[float], lo: Sequence[float], hi: Sequence[float],
         fixed: dict[int, float] | None = None, max_nfev: int = 400,
         prior: Callable[[np.ndarray], np.ndarray] | None = None
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares on the heading; returns (params, covariance of the free ones, residual). `prior`: extra
    residual rows of the full parameter vector (a random walk's increments, weighted), part of the objective
    and of the Jacobian, not of the residual returned or its variance."""
    from scipy.optimize import least_squares

    fixed = fixed or {}
    free = [i for i in range(len(x0)) if i not in fixed]

    def full(p: np.ndarray) -> list[float]:
        out = list(x0)
        for i, v in fixed.items():
            out[i] = v
        for j, i in enumerate(free):
            out[i] = float(p[j])
        return out

    def resid(p: np.ndarray) -> np.ndarray:
        q = full(p)
        psi, _ = simulate(q, order, w.rudder)
        if prior is None:
            return psi - w.heading
        return np.concatenate((psi - w.heading, prior(np.asarray(q))))

    p0 = np.array([x0[i] for i in free])
    lo_f = np.array([lo[i] for i in free])
    hi_f = np.array([hi[i] for i in free])
    p0 = np.clip(p0, lo_f + 1e-12 * np.abs(lo_f), hi_f - 1e-12 * np.abs(hi_f))
    res = least_squares(resid, p0, bounds=(lo_f, hi_f), x_scale="jac", max_nfev=max_nfev)
    r = res.fun[: len(w.heading)]
    n, k = len(r), len(free)
    J = res.jac
    try:
        jtj_inv = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        jtj_inv = np.full((k, k), np.inf)
    s2 = float(r @ r) / max(1, n - k)
    cov = jtj_inv * s2 * (n / _neff(r))
    return np.array(full(res.x)), cov, r


def _best_fit(w: Window, starts: Sequence[Sequence[float]], lo: Sequence[float], hi: Sequence[float]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
    """The second-order least squares (`_fit`) from each start; the one with the lowest residual RMS as
    (params, covariance, residual, rms), None when every start failed."""
    best = None
    for x0 in starts:
        try:
            p, cov, res = _fit(w, 2, x0, lo, hi)
        except (ValueError, np.linalg.LinAlgError):
            continue
        rms = float(np.sqrt(np.mean(res ** 2)))
        if best is None or rms < best[3]:
            best = (p, cov, res, rms)
    return best


def _ci(v: float, var: float) -> tuple[float, float]:
    h = 1.96 * math.sqrt(var) if var >= 0 and math.isfinite(var) else math.inf
    return (v - h, v + h)


def fit_first(w: Window) -> Fit:
    d0 = float(np.mean(w.rudder))
    r0 = float(w.rot[0])
    best = None
    for T0 in (30.0, 100.0, 300.0):
        # K from the mean turn over the window's halves is too rough: start from a typical ship's
        x0 = [0.1, T0, d0, float(w.heading[0]), r0]
        lo = [1e-4, 1.0, -0.6, -1e3, -0.5]
        hi = [5.0, 3000.0, 0.6, 1e3, 0.5]
        p, cov, res = _fit(w, 1, x0, lo, hi)
        rms = float(np.sqrt(np.mean(res ** 2)))
        if best is None or rms < best[3]:
            best = (p, cov, res, rms)
    assert best is not None
    p, cov, res, rms = best
    K, T, off = float(p[0]), float(p[1]), float(p[2])
    return Fit(1, K, T, off, _ci(K, cov[0, 0]), _ci(T, cov[1, 1]), math.degrees(rms), params=tuple(p))


LOWPASS_S = 4.0  # the instrumental-variable fit's prefilter (rudder and rate alike): wave yaw, gyro noise


def _prefilter(x: np.ndarray) -> np.ndarray:
    """The same causal second-order low-pass on the rudder and the rate (the relation between them kept)."""
    from scipy.signal import butter, lfilter, lfilter_zi

    b, a = butter(2, 2.0 * DT / (2.0 * math.pi * LOWPASS_S))  # cut-off 1 / (2 pi LOWPASS_S) Hz
    y, _ = lfilter(b, a, x, zi=lfilter_zi(b, a) * x[0])
    return np.asarray(y)


def _second_from_arx(th: np.ndarray) -> tuple[float, float, float, float, float] | None:
    """(K, T1, T2, T3, offset) of r[k+1] = a1 r[k] + a2 r[k-1] + b1 d[k] + b2 d[k-1] + c, or None when it is
    not a stable, real-pole, minimum-phase ship."""
    a1, a2, b1, b2, c = (float(x) for x in th)
    disc = a1 * a1 + 4.0 * a2
    if disc <= 0:
        return None
    z1 = 0.5 * (a1 + math.sqrt(disc))
    z2 = 0.5 * (a1 - math.sqrt(disc))
    if not (0.0 < z2 < 1.0 and 0.0 < z1 < 1.0):
        return None
    den = 1.0 - a1 - a2
    gain = (b1 + b2) / den
    if not gain > 0:
        return None
    T1, T2 = -DT / math.log(z1), -DT / math.log(z2)
    if abs(b1) < 1e-15:
        return None
    zq = -b2 / b1  # the discrete zero
    T3 = -DT / math.log(zq) if 0.0 < zq < 1.0 else 0.0
    off = -c / (gain * den)
    return gain, T1, T2, T3, off


Arx = tuple[np.ndarray, np.ndarray, np.ndarray]


def _iv(w: Window, K: float, T1: float, T2: float, T3: float, off: float) -> Arx | None:
    """One refined instrumental-variable step: instruments from the model's noise-free rate."""
    b, a = _discrete(K, T1, T2, T3)
    d = w.rudder
    rs = _lfilter(b, a, d - off, float(np.mean(w.rot[:20])) / K)
    r = _prefilter(w.rot)
    df = _prefilter(d)
    rsf = _prefilter(rs)
    y = r[2:]
    phi = np.column_stack([r[1:-1], r[:-2], df[1:-1], df[:-2], np.ones(len(y))])
    z = np.column_stack([rsf[1:-1], rsf[:-2], df[1:-1], df[:-2], np.ones(len(y))])
    try:
        zp = np.linalg.inv(z.T @ phi)
    except np.linalg.LinAlgError:
        return None
    th = zp @ (z.T @ y)
    e = y - phi @ th
    s2 = float(e @ e) / max(1, len(y) - 5)
    cov = zp @ (z.T @ z) @ zp.T * s2 * (len(y) / _neff(e))
    return th, cov, e


def fit_second_iv(w: Window, first: Fit) -> Fit | None:
    """The second-order model by refined instrumental variables on the (low-passed) rate: consistent when
    the disturbance (waves, gusts) enters as a yaw moment, which biases an output-error fit on the heading;
    started from the first-order fit, iterated."""
    K, T1, T2, T3, off = first.K, first.T * 1.2, first.T * 0.1, first.T * 0.3, first.offset
    for _ in range(8):
        step = _iv(w, K, T1, T2, T3, off)
        if step is None:
            return None
        conv = _second_from_arx(step[0])
        if conv is None:
            return None
        K, T1, T2, T3, off = conv
    r0 = float(np.mean(w.rot[:20]))
    psi, _ = simulate((K, T1, T2, T3, off, 0.0, r0), 2, w.rudder)
    x0 = [K, T1, T2, T3, off, float(np.mean(w.heading - psi)), r0]
    lo = [0.0, 0.0, 0.0, 0.0, -1.0, -1e3, -0.5]
    hi = [10.0, 1e5, 1e5, 1e5, 1.0, 1e3, 0.5]
    params, _, _ = _fit(w, 2, x0, lo, hi, fixed={i: x0[i] for i in range(5)})  # the initial heading, rate
    psi, _ = simulate(params, 2, w.rudder)
    e = psi - w.heading
    # 95 % intervals: the heading's sensitivity to the parameters at the estimate (as an output-error fit
    # would give them), the residual's variance and correlation time
    jac = np.empty((len(e), len(params)))
    for i in range(len(params)):
        h = 1e-6 * max(1e-3, abs(float(params[i])))
        q = params.copy()
        q[i] += h
        jac[:, i] = (simulate(q, 2, w.rudder)[0] - psi) / h
    try:
        cov = np.linalg.inv(jac.T @ jac) * float(e @ e) / max(1, len(e) - 7) * (len(e) / _neff(e))
    except np.linalg.LinAlgError:
        return None
    g = np.array([0.0, 1.0, 1.0, -1.0, 0.0, 0.0, 0.0])
    rms = math.degrees(float(np.sqrt(np.mean(e ** 2))))
    return Fit(2, K, T1 + T2 - T3, off, _ci(K, float(cov[0, 0])), _ci(T1 + T2 - T3, float(g @ cov @ g)), rms,
               T1, T2, T3, params=tuple(float(x) for x in params))


def fit_second_oe(w: Window, first: Fit) -> Fit | None:
    """The second-order model by output error on the heading, started from the first-order fit."""
    K, T, off, psi0, r0 = first.params
    starts = [[K, T * f1, T * f2, T * f3, off, psi0, r0]
              for f1, f2, f3 in ((1.1, 0.08, 0.2), (1.3, 0.15, 0.45), (1.0, 0.03, 0.03))]
    best = _best_fit(w, starts, [1e-4, 1.0, 0.1, 0.0, -0.6, -1e3, -0.5],
                     [5.0, 5000.0, 500.0, 1000.0, 0.6, 1e3, 0.5])
    if best is None:
        return None
    p, cov, res, rms = best
    K2, T1, T2, T3, off2 = (float(x) for x in p[:5])
    if T2 > T1:  # the slow pole first
        T1, T2 = T2, T1
    Teq = T1 + T2 - T3
    g = np.array([0.0, 1.0, 1.0, -1.0])
    var_t = float(g @ cov[:4, :4] @ g)
    return Fit(2, K2, Teq, off2, _ci(K2, cov[0, 0]), _ci(Teq, var_t), math.degrees(rms), T1, T2, T3,
               params=tuple(p))


def fit_second(w: Window, first: Fit) -> Fit | None:
    """The second-order model: output error on the heading (calm water: the best) or refined instrumental
    variables (a seaway's yaw moments), whichever simulates the low-passed rate better."""
    fits = [f for f in (fit_second_oe(w, first), fit_second_iv(w, first)) if f is not None]
    if not fits:
        return None
    return min(fits, key=lambda f: rate_rms(w, f))


NL_MIN_AMP_DEG = 1.5  # the nonlinear model is fitted when the PRBS's rudder amplitude is at least this
ALPHA_MAX = 1e7  # s^2/rad^2: the cubic term's bound (the container ship's spiral: 4e3 .. 8e4)


def prbs_amplitude(w: Window) -> float:
    """The PRBS's rudder amplitude (rad): half the spread between its outer rudder levels (the medians of the
    samples above and below the mean; of the outer third of each side where the PRBS has two levels: the
    larger, from 7 of its 16 bits)."""
    d = w.rudder - float(np.mean(w.rudder))
    hi, lo = d[d > 0], d[d < 0]
    if len(hi) < 10 or len(lo) < 10:
        return 0.0
    amp = 0.5 * (float(np.median(hi)) - float(np.median(lo)))
    hi3, lo3 = hi[hi >= np.percentile(hi, 67)], lo[lo <= np.percentile(lo, 33)]
    outer = 0.5 * (float(np.median(hi3)) - float(np.median(lo3)))
    return outer if outer > 1.6 * amp else amp  # two levels: the outer third well outside the median


def fit_second_nl(w: Window, second: Fit) -> Fit | None:
    """The nonlinear second order (Norrbin / Bech: T1 T2 r'' + (T1 + T2) r' + r + alpha r^3 = K (d + T3 d'))
    by output error on the heading, started from the linear second order and from a cubic worth 10 % of the
    rate at its RMS; alpha >= 0 (a ship whose steady turn rate grows more slowly than the rudder: the
    spiral). K and T = T1 + T2 - T3 are the small-signal model (alpha -> 0): what a larger PRBS, which the
    linear model reads 6-13 % low on the container ship at 2-3 deg, gives back."""
    K, T1, T2, T3, off, psi0, r0 = (float(x) for x in second.params[:4] + second.params[-3:])
    _, r = simulate(second.params, 2, w.rudder)
    rr = float(np.sqrt(np.mean(r ** 2)))
    a_start = min(ALPHA_MAX / 2, 0.1 / max(rr, 1e-6) ** 2)
    starts = [[K, T1, T2, T3, a0, off, psi0, r0] for a0 in (0.0, a_start)]
    best = _best_fit(w, starts, [1e-4, 1.0, 0.05, 0.0, 0.0, -0.6, -1e3, -0.5],
                     [5.0, 5000.0, 500.0, 1000.0, ALPHA_MAX, 0.6, 1e3, 0.5])
    if best is None:
        return None
    p, cov, res, rms = best
    K2, T1, T2, T3, alpha, off2 = (float(x) for x in p[:6])
    if T2 > T1:
        T1, T2 = T2, T1
    Teq = T1 + T2 - T3
    g = np.array([0.0, 1.0, 1.0, -1.0])
    fit = Fit(2, K2, Teq, off2, _ci(K2, cov[0, 0]), _ci(Teq, float(g @ cov[:4, :4] @ g)), math.degrees(rms),
              T1, T2, T3, params=tuple(float(x) for x in p), alpha=alpha)
    fit.alpha_ci = _ci(alpha, float(cov[4, 4]))
    return fit


BIAS_KNOT_S = 60.0  # s between the slowly varying disturbance's knots (the random walk's step)
BIAS_STEP_DEG = 0.3  # the random walk's standard deviation a knot step, rudder-equivalent degrees (its prior)
STIFF_MAX = 0.01  # 1/s: the weathervane stiffness's bound either way (a 10 deg heading error: 0.1 deg/s)


def _weather_bounds(m: int) -> tuple[list[float], list[float]]:
    blim = math.radians(10.0)
    return ([1e-4, 1.0, 0.05, 0.0, 0.0, -STIFF_MAX, -0.6, -1e3, -0.5] + [-blim] * m,
            [5.0, 5000.0, 500.0, 1000.0, ALPHA_MAX, STIFF_MAX, 0.6, 1e3, 0.5] + [blim] * m)


def _walk_prior(m: int, weight: float) -> Callable[[np.ndarray], np.ndarray]:
    """The random walk's increments b_j - b_(j-1) (b_0 = 0) times `weight`: its Gaussian prior as
    least-squares rows."""

    def rows(q: np.ndarray) -> np.ndarray:
        b = np.concatenate(([0.0], q[9:9 + m]))
        return weight * np.diff(b)

    return rows


def fit_weather(w: Window, nl: Fit, knot_s: float | None = BIAS_KNOT_S) -> Fit | None:
    """The nonlinear second order with the weather in the model: the wind's weathervane stiffness c (a steady
    wind's yaw moment grows with the heading's offset from the trial's: T1 T2 r'' + (T1 + T2) r' + r +
    alpha r^3 + c (psi - psi0) = K (d + T3 d' - b(t))) and the slowly varying yaw disturbance b(t) (the
    gusts' and the waves' slow part: a random walk of ``BIAS_STEP_DEG`` a knot, piecewise linear through a
    knot every `knot_s`, estimated with the fit under its prior), by output error on the heading, started from
    the nonlinear fit `nl`. A seaway's disturbance left out of the model biases K and T (the fit follows it
    with the parameters); taken in, it is estimated beside them and its uncertainty widens their intervals
    (the Jacobian holds the knots too). `knot_s` None: the stiffness alone (no disturbance knots)."""
    if not nl.nonlinear or len(nl.params) != 8:
        return None
    n = len(w.rudder)
    m = 0 if knot_s is None else max(1, int(round((n - 1) * DT / knot_s)))
    K, T1, T2, T3, alpha, off, psi0, r0 = (float(x) for x in nl.params)
    sig_e = max(math.radians(nl.rms_deg), w.heading_noise, 1e-5)
    prior = _walk_prior(m, sig_e / math.radians(BIAS_STEP_DEG))
    lo, hi = _weather_bounds(m)
    x0 = [K, T1, T2, T3, alpha, 0.0, off, psi0, r0] + [0.0] * m
    try:
        p, cov, res = _fit(w, 2, x0, lo, hi, prior=prior)
    except (ValueError, np.linalg.LinAlgError):
        return None
    rms = float(np.sqrt(np.mean(res ** 2)))
    K2, T1, T2, T3, alpha, c, off2 = (float(x) for x in p[:7])
    if T2 > T1:
        T1, T2 = T2, T1
    Teq = T1 + T2 - T3
    g = np.array([0.0, 1.0, 1.0, -1.0])
    fit = Fit(2, K2, Teq, off2, _ci(K2, cov[0, 0]), _ci(Teq, float(g @ cov[:4, :4] @ g)), math.degrees(rms),
              T1, T2, T3, params=tuple(float(x) for x in p), alpha=alpha, stiffness=c, bias_knots=m)
    fit.alpha_ci = _ci(alpha, float(cov[4, 4]))
    fit.stiffness_ci = _ci(c, float(cov[5, 5]))
    return fit


def steady_rate(fit: Fit, rudder: float) -> float:
    """The steady turn rate (rad/s) the model gives at `rudder` (rad, from its offset): K d for the linear
    model, the root of r + alpha r^3 = K d for the nonlinear one (the spiral: what the turn planner's rate
    limit needs at a large rudder)."""
    kd = fit.K * rudder
    a = fit.alpha or 0.0
    if a <= 0.0:
        return kd
    r = kd
    for _ in range(60):  # Newton on f(r) = r + a r^3 - K d, monotone
        f = r + a * r ** 3 - kd
        r -= f / (1.0 + 3.0 * a * r * r)
    return r


def rate_rms(w: Window, fit: Fit) -> float:
    """The low-passed rate's RMS residual of a model simulated from the rudder (deg/s): how the models
    compare where the heading's residual is dominated by the seaway's wander."""
    _, r = simulate(fit.params, fit.order, w.rudder)
    return math.degrees(float(np.sqrt(np.mean((_prefilter(w.rot) - _prefilter(r)) ** 2))))


def fit_turn(w: Window, small: Fit) -> tuple[float, float]:
    """K over the relay, the small-signal model's time constants and offset held: (K_turn, rms deg)."""
    x0 = list(small.params)
    n = len(x0)
    x0[n - 2], x0[n - 1] = float(w.heading[0]), float(w.rot[0])
    lo = [1e-4] + [0.0] * (n - 3) + [-1e3, -0.5]
    hi = [5.0] + [5000.0] * (n - 3) + [1e3, 0.5]
    fixed = {i: x0[i] for i in range(1, n - 2)}  # the time constants and the offset
    p, _, res = _fit(w, small.order, x0, lo, hi, fixed=fixed)
    return float(p[0]), math.degrees(float(np.sqrt(np.mean(res ** 2))))


# ---- the spread of the estimate under the log's own disturbance -------------------------------------------

SPREAD_REPLICAS = 10  # synthetic trials of the bootstrap
SPREAD_NFEV = 120  # a replica's fit: evaluations at most (it starts at the estimate)
MAX_K_SPREAD = 0.05  # the 95 % half-width of K over K beyond which the log cannot identify (the goal: 5 %)
MAX_T_SPREAD = 0.10  # the same for T (10 %)
NOISE_FLOOR = 1.5  # a fit residual up to this many times the heading sensor's noise is noise: no refits


def refit(w: Window, fit: Fit) -> Fit | None:
    """The model of `fit` fitted again by output error on `w`'s heading, started from `fit`'s parameters."""
    p = list(fit.params)
    prior = None
    if fit.order == 1:
        lo = [1e-4, 1.0, -0.6, -1e3, -0.5]
        hi = [5.0, 3000.0, 0.6, 1e3, 0.5]
    elif fit.stiffness is not None:
        lo, hi = _weather_bounds(fit.bias_knots)
        sig_e = max(math.radians(fit.rms_deg), w.heading_noise, 1e-5)
        prior = _walk_prior(fit.bias_knots, sig_e / math.radians(BIAS_STEP_DEG))
    elif fit.nonlinear:
        lo = [1e-4, 1.0, 0.05, 0.0, 0.0, -0.6, -1e3, -0.5]
        hi = [5.0, 5000.0, 500.0, 1000.0, ALPHA_MAX, 0.6, 1e3, 0.5]
    else:
        lo = [1e-4, 1.0, 0.05, 0.0, -0.6, -1e3, -0.5]
        hi = [5.0, 5000.0, 500.0, 1000.0, 0.6, 1e3, 0.5]
    try:
        q, _, res = _fit(w, fit.order, p, lo, hi, max_nfev=SPREAD_NFEV, prior=prior)
    except (ValueError, np.linalg.LinAlgError):
        return None
    rms = math.degrees(float(np.sqrt(np.mean(res ** 2))))
    if fit.order == 1:
        return Fit(1, float(q[0]), float(q[1]), float(q[2]), (0.0, 0.0), (0.0, 0.0), rms, params=tuple(q))
    T1, T2, T3 = sorted((float(q[1]), float(q[2])), reverse=True) + [float(q[3])]
    if fit.stiffness is not None:
        return Fit(2, float(q[0]), T1 + T2 - T3, float(q[6]), (0.0, 0.0), (0.0, 0.0), rms, T1, T2, T3,
                   params=tuple(q), alpha=float(q[4]), stiffness=float(q[5]), bias_knots=fit.bias_knots)
    if fit.nonlinear:
        return Fit(2, float(q[0]), T1 + T2 - T3, float(q[5]), (0.0, 0.0), (0.0, 0.0), rms, T1, T2, T3,
                   params=tuple(q), alpha=float(q[4]))
    return Fit(2, float(q[0]), T1 + T2 - T3, float(q[4]), (0.0, 0.0), (0.0, 0.0), rms, T1, T2, T3,
               params=tuple(q))


def spread(w: Window, fit: Fit, replicas: int = SPREAD_REPLICAS) -> tuple[tuple[float, float],
                                                                         tuple[float, float]]:
    """95 % intervals of K and T from synthetic trials: the model's heading from the measured rudder plus
    the fit's own residual (the seaway's yaw and the sensors' noise as this log had them), its increments
    shifted round the window (a block of the disturbance moved against the PRBS), fitted again. The
    Jacobian's intervals assume a residual that is noise; in a seaway it is the disturbance's own heading
    wander, which the fit partly follows (K and T trade against it), and only a refit shows how much."""
    start = fit
    if fit.stiffness is not None:
        # the weather model: its estimated slow disturbance is the log's disturbance too, shifted with the
        # residual (the replicas start from no disturbance: it is found again, not given)
        start = Fit(**{**fit.__dict__, "params": tuple(fit.params[:9]) + (0.0,) * fit.bias_knots})
    psi, _ = simulate(start.params, fit.order, w.rudder)
    e = w.heading - psi
    de = np.diff(e)
    n = len(de)
    ks, ts = [], []
    for i in range(replicas):
        shift = (i + 1) * n // (replicas + 1)
        star = psi + np.concatenate(([e[0]], e[0] + np.cumsum(np.roll(de, shift))))
        f = refit(Window(w.t, w.t0, star, w.rot, w.rudder, w.stw, w.heading_noise), start)
        # a replica that runs off to a pole at the bounds (K and T growing together: the heading's wander
        # read as an integrator) counts as a failed identification
        ks.append(f.K if f is not None else math.inf)
        ts.append(f.T if f is not None else math.inf)

    def ci(v: float, xs: list[float]) -> tuple[float, float]:
        # robust: 1.4826 x the median absolute deviation about the estimate (the replicas' offset from it,
        # the fit's bias under this disturbance, widens it too); one replica in four lost: unbounded
        d = np.sort(np.abs(np.asarray(xs) - v))
        if not math.isfinite(float(d[(3 * len(d)) // 4 - 1])):
            return (-math.inf, math.inf)
        h = 1.96 * 1.4826 * float(np.median(d))
        return (v - h, v + h)

    return ci(fit.K, ks), ci(fit.T, ts)


# ---- the best any unbiased estimator could do: the Cramer-Rao bound --------------------------------------

CRB_SMOOTH = 9  # bins: the disturbance's spectrum, the residual's periodogram smoothed over this many


@dataclass
class Bound:
    """The Cramer-Rao bound of K and T (first-order equivalent) for the log's rudder and disturbance."""

    K_pct: float  # 95 % half-width of K over K, %
    T_pct: float  # the same for T = T1 + T2 - T3
    window_s: float  # the PRBS the bound is for
    need_s: float  # the PRBS length at which both reach MAX_K_SPREAD / MAX_T_SPREAD (the same spectra)


def cramer_rao(w: Window, fit: Fit, residual: np.ndarray | None = None) -> Bound:
    """The Cramer-Rao bound of the second-order model's K and T = T1 + T2 - T3 on the yaw rate, from the
    trial's own rudder (its DFT: the PRBS's spectrum as it was applied) and the disturbance's measured
    spectrum (the periodogram of the fit's rate residual, `residual` or the model's from the rudder,
    smoothed over ``CRB_SMOOTH`` bins): the frequency-domain Fisher information
    F = 2 sum_k Re(J_k^H J_k) / Phi_v(w_k), J_k = dG(jw_k)/dtheta U_k, over the bins from the first to
    Nyquist. A larger disturbance or a weaker excitation in the ship's band widens it; the bound scales
    with 1/sqrt(length) for a longer PRBS of the same spectrum, which gives `need_s`."""
    if fit.order == 2 and fit.T1 is not None and fit.T2 is not None and fit.T3 is not None:
        K, T1, T2, T3 = fit.K, fit.T1, fit.T2, fit.T3
    else:
        K, T1, T2, T3 = fit.K, fit.T, 0.0, 0.0
    d = w.rudder - float(np.mean(w.rudder))
    psi, r = simulate(fit.params, fit.order, w.rudder)
    if residual is None:
        residual = w.rot - r
    n = len(d)
    om = 2.0 * math.pi * np.fft.rfftfreq(n, DT)[1:]
    U = np.fft.rfft(d)[1:]
    ker = np.ones(CRB_SMOOTH) / CRB_SMOOTH

    def spectrum(x: np.ndarray) -> np.ndarray:
        # detrended (the heading's residual may lean: its initial rate), periodogram, smoothed
        tt = np.arange(len(x))
        x = x - np.polyval(np.polyfit(tt, x, 1), tt)
        p = np.abs(np.fft.rfft(x)[1:]) ** 2
        return np.convolve(p, ker, mode="same") / np.convolve(np.ones(len(p)), ker, mode="same")

    # the rate and the heading both measure the yaw: per bin the one that sees it better (in a seaway the
    # same disturbance on both, omega^2 Phi_psi = Phi_r; in calm water the gyro's heading noise is lower
    # than its rate noise below about 0.2 rad/s)
    phi = np.minimum(spectrum(residual), om ** 2 * spectrum(w.heading - psi))
    if n % 2 == 0:  # the Nyquist bin is real: leave it out
        U, om, phi = U[:-1], om[:-1], phi[:-1]
    sj = 1j * om
    p1, p2 = 1.0 + T1 * sj, 1.0 + T2 * sj
    G = K * (1.0 + T3 * sj) / (p1 * p2)
    cols = [G / K, -G * sj / p1]
    g = np.array([0.0, 1.0])
    if fit.order == 2:
        cols += [-G * sj / p2, K * sj / (p1 * p2)]
        g = np.array([0.0, 1.0, 1.0, -1.0])
    J = np.column_stack(cols) * U[:, None]
    if fit.nonlinear:
        # the nonlinear model: the DFT of the simulated rate's sensitivities to K, T1, T2, T3, alpha (central
        # differences through the simulation; the linear model's are the analytic dG/dtheta U above)
        base = np.asarray(fit.params, dtype=float)
        sens = []
        for i in range(5):
            h = 1e-4 * max(abs(float(base[i])), 1e-2 if i < 4 else 1.0)
            up, dn = base.copy(), base.copy()
            up[i] += h
            dn[i] -= h
            ds = (simulate(up, 2, w.rudder)[1] - simulate(dn, 2, w.rudder)[1]) / (2.0 * h)
            sens.append(np.fft.rfft(ds - float(np.mean(ds)))[1:][: len(om)])
        J = np.column_stack(sens)
        g = np.array([0.0, 1.0, 1.0, -1.0, 0.0])
    F = 2.0 * np.real(J.conj().T @ (J / phi[:, None]))
    try:
        cov = np.linalg.inv(F)
    except np.linalg.LinAlgError:
        return Bound(math.inf, math.inf, n * DT, math.inf)
    teq = T1 + T2 - T3
    kp = 1.96 * math.sqrt(max(0.0, float(cov[0, 0]))) / K
    tp = 1.96 * math.sqrt(max(0.0, float(g @ cov @ g))) / teq if teq > 0 else math.inf
    need = n * DT * max((kp / MAX_K_SPREAD) ** 2, (tp / MAX_T_SPREAD) ** 2)
    return Bound(100.0 * kp, 100.0 * tp, n * DT, need)


def check_spread(name: str, fit: Fit, k_ci: tuple[float, float], t_ci: tuple[float, float],
                 bound: Bound | None = None) -> None:
    kh = 0.5 * (k_ci[1] - k_ci[0]) / fit.K
    th = 0.5 * (t_ci[1] - t_ci[0]) / fit.T
    if not (kh <= MAX_K_SPREAD and th <= MAX_T_SPREAD):

        def pct(x: float) -> str:
            return f"+-{100 * x:.0f} %" if math.isfinite(x) and x < 10 else "without bound"

        crb = ""
        if bound is not None:
            need = (f"a PRBS of about {bound.need_s / 60.0:.0f} min" if math.isfinite(bound.need_s)
                    else "no length of this PRBS")
            crb = (f"; the Cramer-Rao bound under this disturbance, the best any unbiased fit could do in "
                   f"its {bound.window_s / 60.0:.0f} min of PRBS: K +-{bound.K_pct:.0f} %, T "
                   f"+-{bound.T_pct:.0f} %; {100 * MAX_K_SPREAD:.0f} % and {100 * MAX_T_SPREAD:.0f} % "
                   f"need {need}")
        raise IdentifyError(
            f"{name}: the yaw disturbance drowns the trial's excitation: fitted again under its own residual "
            f"K varies {pct(kh)}, T {pct(th)} (95 %; at most {100 * MAX_K_SPREAD:.0f} % and "
            f"{100 * MAX_T_SPREAD:.0f} % identify){crb}")


def identify_series(s: Series, spread_check: bool = True, nonlinear: bool = True,
                    weather: bool = False) -> Point:
    """One log's measurements -> its point (IdentifyError when they cannot identify). `spread_check`
    False: without the refits under the log's own residual (the identification before them, for the
    bench's side-by-side figures); `nonlinear` False: without the cubic model (main before it); `weather`
    True: the weather model (`fit_weather`) tried after the cubic one (`autopilot identify --weather`; off
    by default: on the container ship's calm +-3 deg trials it takes 12-23 % off K at 8.4-10.5 m/s, where
    the cubic's own model error puts the residual above the sensor's noise)."""
    name = s.source
    (a, b), relay = trial_windows(s)
    w = window(s, a, b, "PRBS" if relay is not None or s.mode else "log")
    check_excitation(w, name, "PRBS")
    first = fit_first(w)
    swing = math.degrees(float(np.std(w.heading)))
    if swing < MIN_SNR * first.rms_deg:
        raise IdentifyError(f"{name}: too little excitation: the heading swings {swing:.2f} deg (std) "
                            f"against a fit residual of {first.rms_deg:.2f} deg")
    if not (first.K_ci[0] > 0 and math.isfinite(first.T_ci[1])):
        raise IdentifyError(f"{name}: the data do not determine K and T (95 % interval of K "
                            f"{first.K_ci[0]:.4f} .. {first.K_ci[1]:.4f} 1/s)")
    second = fit_second(w, first)
    best = first
    if (second is not None and rate_rms(w, second) < (1.0 - BETTER) * rate_rms(w, first)
            and second.K_ci[0] > 0 and second.T_ci[0] > 0):
        best = second
    amp = prbs_amplitude(w)
    speed = float(np.mean(w.stw))  # the PRBS's (the relay may slow her a little)
    nl = None
    if nonlinear and second is not None and math.degrees(amp) >= NL_MIN_AMP_DEG:
        # a larger PRBS reaches the yaw's nonlinear range: the small-signal model from the nonlinear fit,
        # over the PRBS and the relay after it together (the relay's 10 deg pin the cubic, which a PRBS of
        # one amplitude trades with K)
        wn = w
        if relay is not None:
            try:
                wn = window(s, a, relay[1], "PRBS and relay")
            except IdentifyError:
                wn = w
        nl = fit_second_nl(wn, second)
        if nl is not None and nl.K_ci[0] > 0 and nl.T > 0:
            best = nl
            w = wn
            if weather:
                # the weather in the model: the slowly varying disturbance where the residual is more than
                # the sensor's noise, the wind's stiffness kept where it is significant (its 95 % interval
                # off 0) or the disturbance is in the model
                noisy = nl.rms_deg > NOISE_FLOOR * math.degrees(w.heading_noise)
                wf = fit_weather(w, nl, BIAS_KNOT_S if noisy else None)
                ci = wf.stiffness_ci if wf is not None else None
                if (wf is not None and ci is not None and wf.K_ci[0] > 0 and wf.T > 0
                        and (noisy or ci[0] > 0 or ci[1] < 0)):
                    best = wf
                    nl = wf
    if spread_check and best.rms_deg > NOISE_FLOOR * math.degrees(w.heading_noise):
        # the residual is a disturbance, not the sensor's noise: how far it moves the estimate decides
        k_ci, t_ci = spread(w, best)
        check_spread(name, best, k_ci, t_ci, cramer_rao(w, best))
        best.K_ci = (min(best.K_ci[0], k_ci[0]), max(best.K_ci[1], k_ci[1]))
        best.T_ci = (min(best.T_ci[0], t_ci[0]), max(best.T_ci[1], t_ci[1]))
    psi1, r1 = simulate(first.params, 1, w.rudder)
    sig: dict[str, Any] = {"heading": w.heading, "rot": w.rot, "rudder": w.rudder, "psi1": psi1, "r1": r1}
    if second is not None:
        psi2, r2 = simulate(second.params, 2, w.rudder)
        sig.update(psi2=psi2, r2=r2)
    if nl is not None:
        psi3, r3 = simulate(nl.params, 2, w.rudder)
        sig.update(psi3=psi3, r3=r3)
    pt = Point(name, speed, first, second, best, window=(a, b), t=w.t, signals=sig,
               bound=cramer_rao(w, best), wind=w.wind_n is not None, amplitude_deg=math.degrees(amp),
               linear=second if best is nl else None)
    if relay is not None:
        try:
            wr = window(s, relay[0], relay[1], "relay", min_s=30.0)
        except IdentifyError:
            wr = None
        if wr is not None:
            k_turn, rms = fit_turn(wr, best)
            pt.K_turn = k_turn
            pt.turn_rms_deg = rms
            pt.turn_amplitude_deg = math.degrees(float(np.max(np.abs(wr.rudder - best.offset))))
    return pt


# ---- outputs ---------------------------------------------------------------------------------------------

def as_json(points: Sequence[Point]) -> dict[str, Any]:
    return {"points": [p.as_json() for p in points]}


def bank_toml(points: Sequence[Point], u_nom: float, name: str = "identified") -> str:
    if not points:
        raise IdentifyError("no point identified: no bank")
    lines = [
        "# Nomoto bank identified from sea trials (autopilot identify): K in 1/s, T in s, the first-order",
        "# equivalent of the model that fits best (T = T1 + T2 - T3 where the second order is kept);",
        "# positive rudder = bow to starboard. offset_deg: the rudder that keeps the ship straight (weather",
        "# helm); K_turn: the gain at the relay's large rudder (turn planning), 1/s. alpha (the nonlinear",
        "# fit of a larger PRBS): T1 T2 r'' + (T1 + T2) r' + r + alpha r^3 = K (d + T3 d'), K and T its",
        "# small-signal model; r_turn_10deg the steady turn rate it gives at 10 deg of rudder.",
        f'name = "{name}"',
        f"u_nom = {u_nom!r}",
        'sign = "starboard-positive"',
    ]
    for p in points:
        b = p.best
        lines += ["", "[[points]]", f"speed_ratio = {p.speed / u_nom!r}", f"speed = {p.speed!r}",
                  f"K = {b.K!r}   # 1/s", f"T = {b.T!r}   # s"]
        if b.order == 2:
            lines += [f"T1 = {b.T1!r}", f"T2 = {b.T2!r}", f"T3 = {b.T3!r}"]
        lines += [f"offset_deg = {math.degrees(b.offset)!r}", f"fit_rms_deg = {b.rms_deg!r}"]
        if b.alpha is not None:
            # the nonlinear fit: K, T above are its small-signal model; the cubic and the steady turn rate
            # it gives at 10 deg of rudder (the spiral), for the turn planner
            lines += [f"alpha = {b.alpha!r}   # s^2/rad^2: r + alpha r^3 = K (rudder - offset), steady",
                      f"r_turn_10deg = {steady_rate(b, math.radians(10.0))!r}   # rad/s"]
        if p.K_turn is not None:
            lines += [f"K_turn = {p.K_turn!r}", f"turn_amplitude_deg = {p.turn_amplitude_deg!r}"]
    return "\n".join(lines) + "\n"


def text(points: Sequence[Point]) -> str:
    out = ["Nomoto models identified from the trials (+ rudder = bow to starboard; 95 % intervals)",
           " U m/s   K 1/s   [95 %]             T s    [95 %]         offset deg  rms deg  model"
           "   T1 s    T2 s    T3 s   K_turn"]
    for p in points:
        b = p.best
        o2 = (f"  {b.T1:6.1f}  {b.T2:6.2f}  {b.T3:6.2f}" if b.order == 2 else " " * 24)
        kt = f"  {p.K_turn:.4f}" if p.K_turn is not None else ""
        model = _model_name(b)
        out.append(f"{p.speed:6.2f}  {b.K:.5f} [{b.K_ci[0]:.5f} {b.K_ci[1]:.5f}]  {b.T:6.1f} "
                   f"[{b.T_ci[0]:6.1f} {b.T_ci[1]:6.1f}]  {math.degrees(b.offset):+8.2f}  {b.rms_deg:7.3f}  "
                   f"{model}" + o2 + kt)
        if b.alpha is not None:
            ac = b.alpha_ci or (math.nan, math.nan)
            out.append(f"        cubic: alpha {b.alpha:.4g} s^2/rad^2 [{ac[0]:.3g} {ac[1]:.3g}] (K, T above: "
                       f"its small-signal model); steady turn at 10 deg "
                       f"{math.degrees(steady_rate(b, math.radians(10.0))):.3f} deg/s "
                       f"(linear K d: {math.degrees(b.K * math.radians(10.0)):.3f})")
            if b.stiffness is not None:
                sc = b.stiffness_ci or (math.nan, math.nan)
                out.append(f"        weather: the wind's weathervane stiffness {b.stiffness:.3g} 1/s "
                           f"[{sc[0]:.3g} {sc[1]:.3g}]"
                           + (f", a slowly varying yaw disturbance through {b.bias_knots} knots"
                              if b.bias_knots else ""))
            if p.linear is not None:
                lf = p.linear
                out.append(f"        linear second order: K {lf.K:.5f}, T {lf.T:.1f} s, "
                           f"rms {lf.rms_deg:.3f} deg")
        if b.order == 2:
            f = p.first
            out.append(f"        first order: K {f.K:.5f}, T {f.T:.1f} s, rms {f.rms_deg:.3f} deg")
        out.append(f"        PRBS amplitude {p.amplitude_deg:.2f} deg")
        if p.bound is not None:
            bd = p.bound
            out.append(f"        Cramer-Rao bound (95 %): K +-{bd.K_pct:.1f} %, T +-{bd.T_pct:.1f} % "
                       f"in {bd.window_s:.0f} s of PRBS")
    return "\n".join(out)


def plot(points: Sequence[Point], outdir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    for p in points:
        s = p.signals
        t = p.t
        fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        ax[0].plot(t, np.degrees(s["heading"]), "k", lw=0.8, label="measured (127250)")
        ax[0].plot(t, np.degrees(s["psi1"]), "C0", lw=1, label="first order")
        if "psi2" in s:
            ax[0].plot(t, np.degrees(s["psi2"]), "C3--", lw=1, label="second order")
        if "psi3" in s:
            ax[0].plot(t, np.degrees(s["psi3"]), "C1-.", lw=1, label="second order + cubic")
        ax[0].set_ylabel("heading, deg")
        ax[0].legend(loc="best", fontsize=8)
        ax[1].plot(t, np.degrees(s["rot"]), "k", lw=0.6, label="measured (127251)")
        ax[1].plot(t, np.degrees(s["r1"]), "C0", lw=1,
                   label=f"first order K {p.first.K:.4f} T {p.first.T:.0f} s")
        if "r2" in s and p.second is not None:
            ax[1].plot(t, np.degrees(s["r2"]), "C3--", lw=1,
                       label=f"second order K {p.second.K:.4f} T1 {p.second.T1:.0f} T2 {p.second.T2:.1f} "
                       f"T3 {p.second.T3:.1f} s")
        if "r3" in s and p.best.alpha is not None:
            ax[1].plot(t, np.degrees(s["r3"]), "C1-.", lw=1,
                       label=f"+ cubic K {p.best.K:.4f} T {p.best.T:.0f} s alpha {p.best.alpha:.3g}")
        ax[1].set_ylabel("yaw rate, deg/s")
        ax[1].legend(loc="best", fontsize=8)
        ax[2].plot(t, np.degrees(s["rudder"]), "C2", lw=1)
        ax[2].axhline(math.degrees(p.best.offset), color="0.5", ls=":", lw=1)
        ax[2].set_ylabel("rudder (127245), deg")
        ax[2].set_xlabel("s from the trial's start")
        fig.suptitle(f"Sea trial at {p.speed:.2f} m/s: measured against predicted")
        fig.tight_layout()
        f = outdir / f"identify-{p.speed:.2f}.png"
        fig.savefig(f, dpi=90)
        plt.close(fig)
        files.append(f)
    return files
