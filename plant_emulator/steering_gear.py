"""Steering gear after the paper's Figure 3 (van Amerongen 1982).

    rudder order --> order limiter (+-max angle) --> [servo lag] --> rate limiter --> rudder angle --> sensor

The gear is advanced exactly over each fixed step (no integration error): with a servo lag T the rudder obeys
d(delta)/dt = sat((delta_c - delta)/T, +-rate); without lag it moves at the full rate until it reaches the
order. Sign: positive angle = rudder to starboard = bow to starboard (project convention).

Profiles:

* ``paper``: +-35 deg, 2.5 deg/s, no lag (the paper's section 2.3; SOLAS II-1/29 asks 35 deg one side to
  30 deg the other in 28 s, i.e. 2.32 deg/s).
* ``mss``: +-10 deg, 5 deg/s with a 1 s servo lag (MSS ``container.m``: delta_dot = sat(delta_c - delta)).

Failures (injected here, never by editing the ship's state): ``stuck`` (the rudder stays where it is),
``slow`` (rate multiplied by a factor < 1, e.g. one pump of two), ``offset`` (the rudder angle sensor reads
angle + offset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GearProfile:
    name: str
    max_angle: float  # rad
    max_rate: float  # rad/s
    lag: float  # s, 0 = no servo lag

    def __post_init__(self) -> None:
        for field in ("max_angle", "max_rate"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"steering gear {field} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.lag) and self.lag >= 0):
            raise ValueError(f"steering gear lag must be finite and >= 0, got {self.lag!r}")


PROFILES: dict[str, GearProfile] = {
    "paper": GearProfile("paper", math.radians(35.0), math.radians(2.5), 0.0),
    "mss": GearProfile("mss", math.radians(10.0), math.radians(5.0), 1.0),
}

FAILURES = ("stuck", "slow", "offset")


def get_profile(profile: str | GearProfile) -> GearProfile:
    if isinstance(profile, GearProfile):
        return profile
    try:
        return PROFILES[profile]
    except KeyError:
        raise ValueError(
            f"unknown steering gear profile {profile!r} (choose from {', '.join(PROFILES)})"
        ) from None


def check_finite(name: str, value: float) -> float:
    """The API edge: NaN or infinite orders raise ValueError naming the field."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def advance(delta: float, target: float, h: float, rate: float, lag: float) -> float:
    """Exact solution over h of d(delta)/dt = sat((target - delta)/lag, +-rate) (lag = 0: rate limit only)."""
    e = target - delta
    ae = abs(e)
    if lag <= 0.0:
        step = rate * h
        return target if ae <= step else delta + math.copysign(step, e)
    boundary = rate * lag  # |error| below which the lag is no longer rate limited
    rem = h
    if ae > boundary:
        t1 = (ae - boundary) / rate
        if t1 >= h:
            return delta + math.copysign(rate * h, e)
        rem = h - t1
        ae = boundary
    return target - math.copysign(ae * math.exp(-rem / lag), e)


class SteeringGear:
    """Order limiter, servo lag, rate limiter and rudder angle sensor, with injectable failures."""

    def __init__(self, profile: str | GearProfile = "mss", angle: float = 0.0) -> None:
        self.profile = get_profile(profile)
        self._max = self.profile.max_angle
        self.angle = self._limit(check_finite("rudder angle", angle))
        self.order = self.angle
        self.stuck = False
        self.rate_factor = 1.0
        self.sensor_offset = 0.0

    def _limit(self, value: float) -> float:
        m = self.profile.max_angle
        return m if value > m else (-m if value < -m else value)

    def set_order(self, rudder_order: float) -> None:
        """A new rudder order (rad, + = starboard); limited to the profile's angle. NaN/inf -> ValueError."""
        v = rudder_order
        if v.__class__ is not float or v - v != 0.0:  # fast path for finite floats (NaN, inf give NaN)
            v = check_finite("rudder_order", v)
        m = self._max
        self.order = m if v > m else (-m if v < -m else v)

    @property
    def rate(self) -> float:
        return self.profile.max_rate * self.rate_factor

    def step(self, h: float) -> float:
        """Advance h seconds; returns the new rudder angle (rad)."""
        angle = self.angle
        if angle != self.order and not self.stuck:
            angle = self.angle = advance(angle, self.order, h, self.rate, self.profile.lag)
        return angle

    def sensor_angle(self) -> float:
        """What the rudder angle sensor on the stock reads (rad)."""
        return self.angle + self.sensor_offset

    # failures ---------------------------------------------------------------------------------------
    def fail(self, kind: str, value: float | None = None) -> None:
        """Inject a failure: ``stuck``; ``slow`` (value = rate factor, default 0.5); ``offset`` (rad)."""
        if kind == "stuck":
            self.stuck = True
        elif kind == "slow":
            factor = 0.5 if value is None else check_finite("rate factor", value)
            if not 0.0 < factor <= 1.0:
                raise ValueError(f"rate factor must be in (0, 1], got {factor!r}")
            self.rate_factor = factor
        elif kind == "offset":
            self.sensor_offset = check_finite("sensor offset", 0.0 if value is None else value)
        else:
            raise ValueError(f"unknown steering gear failure {kind!r} (choose from {', '.join(FAILURES)})")

    def clear(self, kind: str | None = None) -> None:
        """Clear one failure, or all of them."""
        if kind not in (None, *FAILURES):
            raise ValueError(f"unknown steering gear failure {kind!r}")
        if kind in (None, "stuck"):
            self.stuck = False
        if kind in (None, "slow"):
            self.rate_factor = 1.0
        if kind in (None, "offset"):
            self.sensor_offset = 0.0
