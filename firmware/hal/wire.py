"""Wire units of the firmware core (NMEA 2000 raw integers) and the HAL's validity limits.

The core works in NMEA 2000 wire units (docs/architecture.md, "Firmware core I/O"):

| quantity | unit | valid raw range accepted by the HAL |
|---|---|---|
| heading | 0.0001 rad, uint16 | 0 .. 62831 (62832 = 2π wraps to 0) |
| rate of turn | 3.125e-8 rad/s, int32 | ±`ROT_MAX` (1 rad/s, far beyond any ship) |
| speed through water | 0.01 m/s, uint16 | 0 .. `STW_MAX` (30 m/s, 58 kn) |
| rudder angle | 0.0001 rad, int16 | ±`RUDDER_MAX` (45°) |

The HAL converts NMEA 0183 text (degrees, knots, degrees per minute) to these units, and checks NMEA 2000
raw values against the same limits; anything else (NaN, infinite, out of range, "not available" or "error"
sentinels) is dropped and counted before it can reach the core. Floats are allowed here (the HAL is not
the core); a microcontroller port would parse the decimal text into integers the same way.
"""

from __future__ import annotations

import math
from functools import reduce
from operator import xor

from bus.n2k.pgns import PGNS
from bus.n2k.pgns import S16_ERR as S16_ERR  # re-exported for the HAL: one owner of the sentinels
from bus.n2k.pgns import S16_NA as S16_NA
from bus.n2k.pgns import S32_ERR as S32_ERR
from bus.n2k.pgns import S32_NA as S32_NA
from bus.n2k.pgns import U16_ERR as U16_ERR
from bus.n2k.pgns import U16_NA as U16_NA
from bus.n2k.pgns import U32_MAX as U32_MAX
from bus.n2k.pgns import U32_NA as U32_NA
from bus.nmea0183 import KMH_PER_KN as KMH_PER_KN  # one owner of the knot
from bus.nmea0183 import KNOT as KNOT
from bus.nmea0183 import NM as NM

# the wire resolutions, from the PGN table (the owner)
HEADING_RES = PGNS[127250].field("heading").resolution  # rad (0.0001)
RUDDER_RES = PGNS[127245].field("angleOrder").resolution  # rad (0.0001)
ROT_RES = PGNS[127251].field("rate").resolution  # rad/s (3.125e-8)
STW_RES = PGNS[128259].field("speedWaterReferenced").resolution  # m/s (0.01)
ROT_ORDER_RES = PGNS[127237].field("rateOfTurnOrder").resolution  # rad/s (3.125e-5, 127237 rate of turn)
_PER_RAD = round(1.0 / HEADING_RES)  # 10000 units of heading and rudder per rad (an exact integer)
_PER_M_S = round(1.0 / STW_RES)  # 100 units of speed per m/s

HEADING_FULL = 62832  # 2π in 0.0001 rad, rounded: values reaching it wrap to 0
HEADING_MAX = 62831
ROT_MAX = 32_000_000  # 1 rad/s
STW_MAX = 3000  # 30 m/s
RUDDER_MAX = 7854  # 45 deg

DEG = math.pi / 180.0

# operator commands: a radius of turn (m) and a rate of turn order; the core's own bounds
# (firmware/core/io.py RADIUS_MIN / RADIUS_MAX; tests/nodes/test_hal_turn_orders.py checks they agree)
RADIUS_MIN = 50
RADIUS_MAX = 30000
ROT_ORDER_SCALE = round(ROT_ORDER_RES / ROT_RES)  # 127237's rate of turn order -> the core's unit (1000)

_ROUND = round


def checksum(data: bytes) -> int:
    """The NMEA 0183 checksum: XOR of the bytes between "$" and "*" (both excluded). The HAL's one
    checksum, for the sentences it reads (`n0183_in`) and writes (`outputs`), as a C port would have it."""
    return reduce(xor, data, 0)


def heading_from_rad(rad: float) -> int | None:
    """0.0001 rad integer of a true heading in rad, wrapped to 0..62831; None for NaN/inf."""
    x = rad * _PER_RAD
    if not math.isfinite(x):
        return None
    return _ROUND(x) % HEADING_FULL


def heading_from_deg(deg: float) -> int | None:
    """A heading in degrees (NMEA 0183) to 0.0001 rad, None if not finite or outside 0..360."""
    if not (0.0 <= deg <= 360.0):  # also False for NaN
        return None
    return _ROUND(deg * DEG * _PER_RAD) % HEADING_FULL


def rot_from_deg_per_min(dpm: float) -> int | None:
    """Rate of turn in °/min (NMEA 0183 ROT, '-' = bow to port) to 3.125e-8 rad/s; None if invalid."""
    x = dpm * (DEG / 60.0) / ROT_RES
    if not (-ROT_MAX - 0.5 < x < ROT_MAX + 0.5):  # also False for NaN and for a product that overflowed
        return None
    return _ROUND(x)


def stw_from_knots(kn: float) -> int | None:
    """Speed through water in knots to 0.01 m/s; None if not finite, negative or beyond STW_MAX."""
    x = kn * KNOT * _PER_M_S
    if not (0.0 <= x < STW_MAX + 0.5):  # also False for NaN, inf and negative speeds
        return None
    return _ROUND(x)


def rudder_from_deg(deg: float) -> int | None:
    """Rudder angle in degrees (NMEA 0183 RSA, '-' = port) to 0.0001 rad; None if invalid."""
    x = deg * DEG * _PER_RAD
    if not (-RUDDER_MAX - 0.5 < x < RUDDER_MAX + 0.5):  # also False for NaN and overflowed products
        return None
    return _ROUND(x)


def radius_from_nm(nm: float) -> int | None:
    """A radius of turn in nautical miles (HTC) to metres; None unless finite and within the core's range."""
    x = nm * NM
    if not (RADIUS_MIN - 0.5 <= x < RADIUS_MAX + 0.5):  # also False for NaN and inf
        return None
    return _ROUND(x)


XTE_MAX = 1 << 24  #: 0.01 m: the largest cross-track error the HAL passes (168 km; the core clamps there)
DIST_MAX = 1 << 24  #: 0.01 m: the largest distance to the destination the HAL passes (168 km)


def dist_from_nm(nm: float) -> int | None:
    """A distance in nautical miles (XTE, APB, RMB) to 0.01 m; None unless finite, >= 0, within DIST_MAX."""
    x = nm * NM * 100.0
    if not (0.0 <= x <= DIST_MAX):  # also False for NaN and inf
        return None
    return _ROUND(x)


def heading_to_deg(raw: int) -> float:
    return raw * HEADING_RES / DEG


def rudder_to_deg(raw: int) -> float:
    return raw * RUDDER_RES / DEG


def valid_heading_raw(raw: int) -> bool:
    return 0 <= raw <= HEADING_MAX


def valid_rot_raw(raw: int) -> bool:
    return -ROT_MAX <= raw <= ROT_MAX


def valid_stw_raw(raw: int) -> bool:
    return 0 <= raw <= STW_MAX


def valid_rudder_raw(raw: int) -> bool:
    return -RUDDER_MAX <= raw <= RUDDER_MAX
