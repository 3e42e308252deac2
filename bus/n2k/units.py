"""Engineering units above the raw codec: raw field integers <-> SI values (floats), for plant and tools.

* `to_si(pgn, raw)`: numbers become raw x resolution in the field's SI unit (rad, rad/s, m/s, s, m; latitude
  and longitude stay in degrees, as in canboat and PyPI nmea2000); lookups stay integer codes; "not
  available" becomes None. The error and reserved sentinels (max - 1, max - 2 of fields of 4 bits or more)
  also become None in `to_si`; `status(pgn, raw)` tells which sentinel a field holds.
* `from_si(pgn, values)`: None -> "not available"; NaN or `ERROR` -> the field's error sentinel (a sensor
  that reads NaN reports "error" on the wire); a finite value is rounded to the nearest raw step and must be
  inside the field's valid range, else `EncodeError` with the field, the value and the range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Final

from bus.n2k.pgns import (
    LOOKUP,
    NUMBER,
    PGN_FIELD,
    PGNS,
    STRING_FIX,
    EncodeError,
    Field,
    PgnDef,
    error_value,
    max_valid,
    min_valid,
    na_value,
)

__all__ = ["ERROR", "SiValue", "to_si", "from_si", "status", "field_to_si", "field_from_si", "raw_to_si"]


class _ErrorSentinel:
    """Marker for `from_si`: send the field's error / out-of-range value."""

    def __repr__(self) -> str:
        return "ERROR"


ERROR: Final = _ErrorSentinel()

SiValue = float | int | str | None


def field_to_si(f: Field, raw: int) -> float | int | None:
    """One raw value in SI (None for n/a, error and reserved sentinels)."""
    if f.kind == LOOKUP:
        return None if (f.length >= 2 and raw == na_value(f)) else raw
    if f.kind == PGN_FIELD:
        return raw
    if f.length >= 2 and raw > max_valid(f):
        return None
    if f.resolution == 1.0:
        return raw
    return raw * f.resolution


def field_from_si(pgn: int, f: Field, value: object) -> int:
    if value is None:
        return na_value(f)
    if value is ERROR:
        ev = error_value(f)
        if ev is None:
            return na_value(f)
        return ev
    if f.kind in (LOOKUP, PGN_FIELD):
        if isinstance(value, bool) or not isinstance(value, int):
            raise EncodeError(f"{pgn}.{f.name}: lookup code must be an integer, got {value!r}")
        if not 0 <= value <= max_valid(f):
            raise EncodeError(f"{pgn}.{f.name}: code {value} outside 0..{max_valid(f)}")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise EncodeError(f"{pgn}.{f.name}: expected a number, got {value!r}")
    x = float(value)
    if math.isnan(x):
        ev = error_value(f)
        return na_value(f) if ev is None else ev
    lo, hi = min_valid(f), max_valid(f)
    if math.isinf(x):
        raise EncodeError(f"{pgn}.{f.name}: {value} is not finite")
    raw = round(x / f.resolution)
    if not lo <= raw <= hi:
        unit = f" {f.unit}" if f.unit else ""
        raise EncodeError(
            f"{pgn}.{f.name}: {value}{unit} outside {lo * f.resolution:g}..{hi * f.resolution:g}{unit}"
        )
    return raw


def _def(pgn: int) -> PgnDef:
    d = PGNS.get(pgn)
    if d is None:
        raise KeyError(f"no layout for PGN {pgn}")
    return d


def raw_to_si(pgn: int, raw: Mapping[str, int]) -> dict[str, float | int | None]:
    """`to_si` for raw integers only (fields of `raw` not in the layout are an error)."""
    return def_to_si(_def(pgn), raw)


def def_to_si(d: PgnDef, raw: Mapping[str, int]) -> dict[str, float | int | None]:
    """`raw_to_si` for a layout given as such (a row of `pgns.PROPRIETARY`, which `PGNS` does not hold)."""
    return {name: field_to_si(d.field(name), v) for name, v in raw.items()}


def to_si(pgn: int, raw: Mapping[str, int | str]) -> dict[str, SiValue]:
    """SI values of decoded raw fields (strings pass through)."""
    d = _def(pgn)
    out: dict[str, SiValue] = {}
    for name, v in raw.items():
        if isinstance(v, str):
            out[name] = v
        else:
            out[name] = field_to_si(d.field(name), v)
    return out


def from_si(pgn: int, values: Mapping[str, object]) -> dict[str, int | str]:
    """Raw field integers (and strings) from SI values; fields not given stay not available."""
    d = _def(pgn)
    out: dict[str, int | str] = {}
    for name, v in values.items():
        try:
            f = d.field(name)
        except KeyError as exc:
            raise EncodeError(str(exc)) from None
        if f.kind == STRING_FIX:
            if not isinstance(v, str):
                raise EncodeError(f"{pgn}.{name}: expected a string, got {v!r}")
            out[name] = v
        elif f.kind in (NUMBER, LOOKUP, PGN_FIELD):
            out[name] = field_from_si(pgn, f, v)
        else:
            raise EncodeError(f"{pgn}.{name} is reserved")
    return out


def status(pgn: int, raw: Mapping[str, int]) -> dict[str, str]:
    """Per field: "ok", "n/a", "error" or "reserved" (which sentinel, if any, the raw value holds)."""
    return def_status(_def(pgn), raw)


def def_status(d: PgnDef, raw: Mapping[str, int]) -> dict[str, str]:
    """`status` for a layout given as such."""
    out: dict[str, str] = {}
    for name, v in raw.items():
        f = d.field(name)
        s = "ok"
        if f.kind in (NUMBER, LOOKUP) and f.length >= 2:
            na = na_value(f)
            if v == na:
                s = "n/a"
            elif f.kind == NUMBER and f.length >= 4 and v == na - 1:
                s = "error"
            elif f.kind == NUMBER and f.length >= 4 and v == na - 2:
                s = "reserved"
        out[name] = s
    return out
