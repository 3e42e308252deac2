"""Build the core's Config (generated constant tables + boot settings) from a bank, the settings and Ts.

This is the only place where the design (floats) turns into the integers the core runs on; the C port's
tables are exported from the same Config (``firmware/design/export_c.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware.core.io import MAX_POINTS, Config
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


@dataclass(frozen=True)
class Design:
    """Everything designed for one bank at one Ts: gains, float coefficients, and the integer Config."""

    bank: Bank
    ts: float
    gains: tuple[PidGains, ...]
    discrete: tuple[DiscretePid, ...]
    config: Config
    settings: Settings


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
    cfg.two_dof = 1 if settings.two_dof else 0
    cfg.freeze_window = min(255, _ticks(FREEZE_WINDOW_S, ts))  # a uint8 in C: 250 ticks at Ts = 0.02 s
    cfg.heading_timeout = _ticks(HEADING_TIMEOUT_S, ts)
    cfg.stw_timeout = _ticks(STW_TIMEOUT_S, ts)
    cfg.rudder_timeout = _ticks(RUDDER_TIMEOUT_S, ts)
    cfg.steer_rate = int(round(STEER_RATE_FRACTION * math.radians(GEAR_RATE_DEG_S) * ts / 1e-4 * 4096))
    cfg.steer_tol = wire_rad(math.radians(2.0))
    cfg.steer_delay = _ticks(STEER_DELAY_S, ts)
    return Design(bank, ts, gains, disc, cfg, settings)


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
