"""System Time 126992 <-> seconds: date (days since 1970-01-01, 16 bits) and time of day (0.0001 s, 32 bits).

The lockstep clock travels as 126992: the plant (time master) sends the simulated time each tick; both sides
convert with these integer-exact helpers, so a tick's time survives the bus exactly (steps of 100 us).
"""

from __future__ import annotations

from typing import Final

from bus.n2k.pgns import U16_MAX

__all__ = ["TIME_SOURCE_CRYSTAL", "TIME_SOURCE_GPS", "to_raw", "from_raw", "system_time_fields"]

TIME_SOURCE_GPS: Final = 0
TIME_SOURCE_CRYSTAL: Final = 5  #: "Local Crystal clock": what a simulator's clock is
_TICKS_PER_DAY: Final = 864_000_000  # 0.0001 s per tick


def to_raw(seconds: float) -> tuple[int, int]:
    """(date, time) raw values of `seconds` since 1970-01-01 00:00 UTC, rounded to 0.0001 s."""
    ticks = round(seconds * 10_000)
    if ticks < 0:
        raise ValueError(f"{seconds} s is before 1970")
    date, tod = divmod(ticks, _TICKS_PER_DAY)
    if date > U16_MAX:
        raise ValueError(f"{seconds} s is beyond the 16-bit date range")
    return date, tod


def from_raw(date: int, time: int) -> float:
    """Seconds since 1970 from the raw date and time fields."""
    return (date * _TICKS_PER_DAY + time) / 10_000


def system_time_fields(seconds: float, sid: int = 255, source: int = TIME_SOURCE_CRYSTAL) -> dict[str, int]:
    """Raw fields of 126992 for `seconds` since 1970 (`bus.n2k.pgns.encode_raw(126992, ...)`)."""
    date, tod = to_raw(seconds)
    return {"sid": sid, "source": source, "date": date, "time": tod}
