"""Build the core's Config (generated constant tables + boot settings) from a bank, the settings and Ts.

This is the only place where the design (floats) turns into the integers the core runs on; the C port's
tables are exported from the same Config (``firmware/design/export_c.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware.core.io import MAX_POINTS, SPEED_W_SHIFT, Config
from firmware.settings import DEFAULTS, Settings

from .banks import Bank, get_bank
from .discretise import DiscretePid, check_ts, discretise
from .imc import PidGains, imc_gains
from .quantise import to_mant_shift

GEAR_MAX_DEG = 35.0
GEAR_RATE_DEG_S = 2.5
STEER_RATE_FRACTION = 0.5  # the feedback must move at least at half the nominal gear rate
HEADING_TIMEOUT_S = 1.0
STW_TIMEOUT_S = 5.0
RUDDER_TIMEOUT_S = 2.0
STEER_DELAY_S = 3.0
FREEZE_WINDOW_S = 5.0  # bit-identical fresh headings while turning for this long: "heading frozen"

# the planned law (firmware/core/planned.py; docs/firmware.md "The planned law")
FINE_PER_RAD = 4096.0 / 1e-4
RQ_SCALE = float(1 << 8)  # firmware.core.io.RQ
RATE_FRACTION = 0.4  # r_max = c K limit: safely under the nonlinear ship's real steady rate at that rudder
ACCEL_FRACTION = 0.3  # a_max = this fraction of K limit / T (the rest of the rudder brakes and corrects)
ZETA = 1.3  # feedback: damping ratio of the error dynamics on the point's Nomoto model
OMEGA_BETA = 2.0  # natural frequency omega_n = OMEGA_BETA / beta (rad/s; beta = 40 s: 0.05 rad/s)
KP_MAX = 3.0  # and at most the omega_n that gives this Kp (slow ships: the feedforward does the turning)
TI_PERIODS = 8.0  # integrator time Ti = TI_PERIODS / omega_n
WAVE_TAU_S = 4.0  # wave filter time constant on the feedback path
# a_max is capped so that the gear reaches the braking rudder (the acceleration feedforward T a_max / K)
# within this fraction of the braking time r_max / a_max (calmlaw: the fast paper plant at 0.4 U_nom)
ACCEL_GEAR_FRACTION = 0.2
DAMP_TAU_S = 2.0  # the damping's rate error r_r - r low-passed over this (the gyro's noise; calmlaw)
# the sea law (weather = auto; docs/firmware.md "Heading keeping in a seaway")
# its omega_n: this fraction of the calm design's, and its damping ratio (seaway, on issue 12's realistic sea
# behind the wave filter: 0.7 / 0.9; seamodel and sealaw 0.34 / 1.17, designed on the broadband Gauss-Markov
# sea, where the feedback itself had to be slow: sea state 6 RMS 1.70-2.03 -> 1.31-1.58 deg, travel -5 %)
SEA_OMEGA = 0.7
SEA_ZETA = 0.9
HELM_TAU_S = 39.0  # the helm observer's two filters (wave yaw above 1/tau does not reach the helm; was 30)
SEA_WAVE_TAU_S = 27.0  # the heading error's filter of the detector (was also the sea law's 2nd wave filter)
# the sea law's wave filter (core change 14): a 2nd-order low-pass at SEA_LP_RAD_S (damping SEA_LP_ZETA) with
# a notch zero at SEA_NOTCH_RAD_S, in the wave band (encounter 0.3-1.5 rad/s, plant_emulator/sea.py)
SEA_LP_RAD_S = 0.1
SEA_LP_ZETA = 0.7
SEA_NOTCH_RAD_S = 0.55
SEA_RATE_TAU_S = 3.0  # the yaw-activity detector's rate filter (against the gyro's noise)
SEA_ACT0_DEG_S = 0.003  # yaw activity (mean |rate error|) up to which the law is the calm one
SEA_ACT1_DEG_S = 0.008  # and from which it is the sea law in full
SEA_ERR1_DEG = 2.5  # low-frequency heading error where the sea law starts to give way to the calm one
SEA_ERR2_DEG = 5.0  # and where the calm law is back in full
SEA_HOLD = 4.0  # after engage and a turn the yaw activity restarts at -4 SEA_ACT0 (Config.swh): the calm law
SPEED_TAU_S = 20.0  # the reference's limits follow the speed log low-passed over this (not its noise)
ORDER_DB_DEG = 0.05  # the order moves only for a change of at least this much (no dither)
# track control (NAV mode, firmware/core/track.py; docs/firmware.md "Track control")
SHIP_LENGTH_M = 175.0  # the container ship (MSS container.m, L = 175 m): the lookahead's length part
# lookahead = LOOKAHEAD_L ship lengths + U * LOOKAHEAD_T * T of the point (its Nomoto T: the heading loop's
# reference is slow to change its rate, the line of sight must be slower)
LOOKAHEAD_L = 1.0
LOOKAHEAD_T = 0.6
NAV_ZETA = 0.5  # the cross-track integral: the track error's poles (e'' + U/D e' + U ki e = 0) this damped
# (0.7 until navturn: 30.8 m at 3.5 m/s before the integral had built up, 27.8 m at 0.5)
NAV_BETA_MAX_DEG = 20.0  # the integral's correction at most this (a 0.5 kn cross current at 3 m/s: 5 deg)
# the ship's lag behind the NAV turn's reference: this times the point's T (s; the wheel-over lead adds half
# the reference's build-up at run time, track.ramp_ticks; the turn's end is aimed inside by it, brake_cm)
WHEEL_OVER_LEAD = 0.15
NAV_TIMEOUT_S = 5.0  # no fresh cross-track error or navigation data this long: position lost


@dataclass(frozen=True)
class PlannedGains:
    """The planned law's float design of one working point (the tables are quantised from it)."""

    K: float
    T: float
    wn: float
    kp: float
    kd: float  # s
    ki: float  # 1/s


def accel_cap(K: float, T: float) -> float:
    """The cap on the reference's acceleration at a working point (rad/s^2): with a_max the acceleration
    feedforward asks for T a_max / K of rudder at once, which the gear reaches after t_g = T a_max / (K gear
    rate); the braking lasts t_b = r_max / a_max; t_g <= ACCEL_GEAR_FRACTION t_b gives
    a_max <= sqrt(f K gear_rate r_max / T), for the design's gear (GEAR_MAX_DEG, GEAR_RATE_DEG_S: the paper's,
    35 deg at 2.5 deg/s) with r_max = RATE_FRACTION K at its stops. From the bank alone, not the settings:
    the C node applies the settings at boot to the exported tables (a gear of its own, the rudder limit, the
    preset rate do not change the cap)."""
    gear = math.radians(GEAR_RATE_DEG_S)
    rmax = RATE_FRACTION * K * math.radians(GEAR_MAX_DEG)
    return math.sqrt(ACCEL_GEAR_FRACTION * K * gear * rmax / T)


def planned_gains(K: float, T: float, beta: float) -> PlannedGains:
    """PD + I on the reference's error, pole placement on K/(s(1+Ts)): T e'' + (1 + K Kd) e' + K Kp e = 0."""
    wn = OMEGA_BETA / beta
    wn_kp = math.sqrt(KP_MAX * K / T)
    if wn_kp < wn:
        wn = wn_kp
    kp = T * wn * wn / K
    kd = max(0.0, (2.0 * ZETA * wn * T - 1.0) / K)
    ki = kp * wn / TI_PERIODS
    return PlannedGains(K, T, wn, kp, kd, ki)


def sea_gains(K: float, T: float, beta: float) -> PlannedGains:
    """The sea design: the calm design's pole placement at SEA_OMEGA of its omega_n, damping SEA_ZETA."""
    wn = planned_gains(K, T, beta).wn * SEA_OMEGA
    kp = T * wn * wn / K
    kd = max(0.0, (2.0 * SEA_ZETA * wn * T - 1.0) / K)
    return PlannedGains(K, T, wn, kp, kd, 0.0)


def _planned_tables(cfg: Config, bank: Bank, settings: Settings, ts: float) -> tuple[PlannedGains, ...]:
    pg = tuple(planned_gains(p.K, p.T, bank.beta) for p in bank.points)
    rate_q = ts * FINE_PER_RAD * RQ_SCALE  # rad/s -> Q(RQ) fine per tick
    acc_q = ts * ts * FINE_PER_RAD * RQ_SCALE  # rad/s^2 -> Q(RQ) fine per tick^2
    tables = {
        "rm": [RATE_FRACTION * g.K * 1e-4 * rate_q for g in pg],
        "am": [ACCEL_FRACTION * g.K * 1e-4 / g.T * acc_q for g in pg],
        "fr": [1.0 / (g.K * rate_q) * FINE_PER_RAD for g in pg],
        "fa": [g.T / (g.K * acc_q) * FINE_PER_RAD for g in pg],
        "gp": [g.kp for g in pg],
        "gd": [g.kd / rate_q * FINE_PER_RAD for g in pg],
        "gi": [g.ki * ts for g in pg],
    }
    for name, vals in tables.items():
        ms = [to_mant_shift(v) for v in vals]
        setattr(cfg, name + "_m", _pad([m for m, _ in ms]))
        setattr(cfg, name + "_s", _pad([s for _, s in ms]))
    # speed following: the points' speeds and per segment the interpolation weight per 0.01 m/s
    us = [int(round(p.speed * 100)) for p in bank.points]
    cfg.us = _pad(us)
    seg = [to_mant_shift(float(1 << SPEED_W_SHIFT) / max(1, us[i + 1] - us[i])) for i in range(len(us) - 1)]
    cfg.ui_m = _pad([m for m, _ in seg])
    cfg.ui_s = _pad([s for _, s in seg])
    cfg.law = 1 if settings.law else 0
    cfg.weather = max(0, min(8, int(settings.weather)))
    gear = math.radians(max(1, int(settings.gear_rate)) / 10.0)
    cfg.order_rate = max(1, int(round(gear * ts * FINE_PER_RAD)))
    cfg.order_db = int(round(math.radians(ORDER_DB_DEG) * FINE_PER_RAD))
    cfg.wf_m, cfg.wf_s = to_mant_shift(1.0 - math.exp(-ts / WAVE_TAU_S))
    cfg.vf_m, cfg.vf_s = to_mant_shift(1.0 - math.exp(-ts / SPEED_TAU_S))
    cfg.rd_m, cfg.rd_s = to_mant_shift(1.0 - math.exp(-ts / DAMP_TAU_S))
    cfg.ac = _pad([min(2**31 - 1, max(1, int(round(accel_cap(g.K, g.T) * acc_q)))) for g in pg])
    cfg.rq_m, cfg.rq_s = to_mant_shift(3.125e-8 * rate_q)
    sg = tuple(sea_gains(p.K, p.T, bank.beta) for p in bank.points)
    for name, vals in {
        "sp": [g.kp for g in sg],
        "sd": [g.kd / rate_q * FINE_PER_RAD for g in sg],
        "qt": [g.T / HELM_TAU_S for g in sg],
    }.items():
        ms = [to_mant_shift(v) for v in vals]
        setattr(cfg, name + "_m", _pad([m for m, _ in ms]))
        setattr(cfg, name + "_s", _pad([s for _, s in ms]))
    cfg.qf_m, cfg.qf_s = to_mant_shift(1.0 - math.exp(-ts / HELM_TAU_S))
    cfg.sf_m, cfg.sf_s = to_mant_shift(1.0 - math.exp(-ts / SEA_RATE_TAU_S))
    cfg.sw_m, cfg.sw_s = to_mant_shift(1.0 - math.exp(-ts / SEA_WAVE_TAU_S))
    q30 = float(1 << 30)  # planned.NOTCH_SHIFT
    cfg.nf = int(round(2.0 * math.sin(0.5 * SEA_LP_RAD_S * ts) * q30))
    cfg.nq = int(round(2.0 * SEA_LP_ZETA * q30))
    cfg.ng = int(round((SEA_LP_RAD_S / SEA_NOTCH_RAD_S) ** 2 * q30))
    a0 = math.radians(SEA_ACT0_DEG_S) * rate_q
    cfg.sa0 = int(round(a0))
    cfg.swh = -int(round(SEA_HOLD * a0))
    cfg.sag_m, cfg.sag_s = to_mant_shift(256.0 / (math.radians(SEA_ACT1_DEG_S) * rate_q - a0))
    cfg.se2 = int(round(math.radians(SEA_ERR2_DEG) * FINE_PER_RAD))
    cfg.seg_m, cfg.seg_s = to_mant_shift(256.0 / (math.radians(SEA_ERR2_DEG - SEA_ERR1_DEG) * FINE_PER_RAD))
    _track_tables(cfg, bank, settings, ts, pg)
    return pg


def lookahead_s(T: float) -> int:
    """The NAV lookahead's time part at a working point (s, at most 255): LOOKAHEAD_T times its T."""
    return int(min(255.0, round(LOOKAHEAD_T * T)))


def lookahead_m(speed: float, T: float) -> float:
    """The NAV lookahead at a working point (m): ship lengths plus the speed times ``lookahead_s(T)``."""
    return LOOKAHEAD_L * SHIP_LENGTH_M + speed * lookahead_s(T)


def _track_tables(cfg: Config, bank: Bank, settings: Settings, ts: float,
                  pg: tuple[PlannedGains, ...]) -> None:
    """NAV mode: lookahead, the cross-track integral, the wheel-over lead, per working point."""
    cfg.nl0 = _pad([int(round(LOOKAHEAD_L * SHIP_LENGTH_M)) for _ in pg])
    cfg.nlt = _pad([lookahead_s(g.T) for g in pg])
    ni = []
    lead = []
    for p, g in zip(bank.points, pg, strict=True):
        d = lookahead_m(p.speed, g.T)
        ki = p.speed / (4.0 * NAV_ZETA * NAV_ZETA * d * d)  # rad/s per m of cross-track error
        ni.append(to_mant_shift(ki * ts * FINE_PER_RAD / 100.0))
        lead.append(int(round(WHEEL_OVER_LEAD * g.T)))
    cfg.ni_m = _pad([m for m, _ in ni])
    cfg.ni_s = _pad([s for _, s in ni])
    cfg.nld = _pad([min(600, v) for v in lead])
    cfg.nbmax = int(round(math.radians(NAV_BETA_MAX_DEG) * FINE_PER_RAD))
    cfg.nav_timeout = _ticks(NAV_TIMEOUT_S, ts)


@dataclass(frozen=True)
class Design:
    """Everything designed for one bank at one Ts: gains, float coefficients, and the integer Config."""

    bank: Bank
    ts: float
    gains: tuple[PidGains, ...]
    discrete: tuple[DiscretePid, ...]
    config: Config
    settings: Settings
    planned: tuple[PlannedGains, ...] = ()
    sea: tuple[PlannedGains, ...] = ()  # the sea law's design per point (weather = auto)


def _pad(values: list[int]) -> tuple[int, ...]:
    return tuple(values + [0] * (MAX_POINTS - len(values)))


def _ticks(seconds: float, ts: float) -> int:
    return max(1, math.ceil(seconds / ts - 1e-9))


def wire_rad(x_rad: float) -> int:
    return int(round(x_rad / 1e-4))


def build_design(bank: Bank, settings: Settings = DEFAULTS, ts: float = 0.1) -> Design:
    check_ts(ts)
    if settings.beta > 0:
        bank = bank.with_beta(settings.beta / 10.0)
    gains = tuple(imc_gains(p.K, p.T, bank.beta) for p in bank.points)
    disc = tuple(discretise(g, ts) for g in gains)
    cfg = Config()
    cfg.ts_ms = int(round(ts * 1000))
    cfg.n_points = len(bank.points)
    cfg.default_point = bank.default_point()
    cfg.thr = _pad([int(round(s * 100)) for s in bank.thresholds()])
    cfg.hyst = int(settings.hysteresis)
    cfg.dwell_ticks = max(0, int(round(settings.dwell * 0.1 / ts)))
    for name, attr in (("kp", "kp"), ("ki", "ki"), ("kd", "kd"), ("da", "a"), ("db", "b"), ("pf", "alpha"),
                       ("pz", "pz"), ("cap", "cap")):
        ms = [to_mant_shift(getattr(d, attr)) for d in disc]
        setattr(cfg, name + "_m", _pad([m for m, _ in ms]))
        setattr(cfg, name + "_s", _pad([s for _, s in ms]))
    cfg.rudder_max = wire_rad(math.radians(GEAR_MAX_DEG))
    cfg.rudder_limit = int(settings.rudder_limit)
    cfg.off_heading_limit = int(settings.off_heading_limit)
    cfg.off_heading_delay = int(settings.off_heading_delay)
    cfg.bumpless = 1 if settings.bumpless else 0
    cfg.rot_preset = int(settings.rot)
    cfg.turn_mode = 1 if settings.turn_mode == 1 else 0
    cfg.radius = int(settings.radius)
    cfg.xte_limit = int(settings.xte_limit)  # NAV (settings format 5); the core clamps at reset
    cfg.lookahead = int(settings.lookahead)
    cfg.two_dof = 1 if settings.two_dof else 0
    cfg.freeze_window = min(255, _ticks(FREEZE_WINDOW_S, ts))  # a uint8 in C: 250 ticks at Ts = 0.02 s
    cfg.heading_timeout = _ticks(HEADING_TIMEOUT_S, ts)
    cfg.stw_timeout = _ticks(STW_TIMEOUT_S, ts)
    cfg.rudder_timeout = _ticks(RUDDER_TIMEOUT_S, ts)
    cfg.steer_rate = int(round(STEER_RATE_FRACTION * math.radians(GEAR_RATE_DEG_S) * ts / 1e-4 * 4096))
    cfg.steer_tol = wire_rad(math.radians(2.0))
    cfg.steer_delay = _ticks(STEER_DELAY_S, ts)
    pg = _planned_tables(cfg, bank, settings, ts)
    sg = tuple(sea_gains(p.K, p.T, bank.beta) for p in bank.points)
    return Design(bank, ts, gains, disc, cfg, settings, pg, sg)


def design_for(bank_name: str = "paper", ts: float = 0.1, settings: Settings = DEFAULTS,
               beta: float | None = None) -> Design:
    return build_design(get_bank(bank_name, beta), settings, ts)


def config_dict(cfg: Config) -> dict[str, int | list[int]]:
    """The Config as plain JSON-able data (for export and reports)."""
    out: dict[str, int | list[int]] = {}
    for name in Config.__slots__:
        v = getattr(cfg, name)
        out[name] = list(v) if isinstance(v, tuple) else int(v)
    return out
