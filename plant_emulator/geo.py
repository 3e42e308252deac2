"""Position on the WGS-84 ellipsoid.

The ship integrates its north/east displacement in metres; each step's increment moves latitude and
longitude through the meridional and prime-vertical radii of curvature at the step's mid latitude,

    M = a (1 - e^2) / (1 - e^2 sin^2 lat)^(3/2),   N = a / sqrt(1 - e^2 sin^2 lat),
    dlat = dN / M,   dlon = dE / (N cos lat),

with a and f of WGS-84 as geographiclib gives them. For increments of a few metres per step this follows
the ellipsoid to far below a metre over hundreds of kilometres (tested against geographiclib's Direct).
"""

from __future__ import annotations

import math

from geographiclib.geodesic import Geodesic

from ._jit import njit

WGS84 = Geodesic.WGS84
A = float(WGS84.a)
F = float(WGS84.f)
E2 = F * (2.0 - F)


@njit
def radii(lat_rad: float) -> tuple[float, float]:
    """(meridional M, prime-vertical N) radii of curvature (m) at a latitude (rad)."""
    s = math.sin(lat_rad)
    w2 = 1.0 - E2 * s * s
    n = A / math.sqrt(w2)
    return n * (1.0 - E2) / w2, n


@njit
def advance(lat_rad: float, lon_rad: float, d_north: float, d_east: float) -> tuple[float, float]:
    """Move a position (rad) by a small north/east displacement (m); midpoint rule in latitude."""
    m, n = radii(lat_rad)
    mid = lat_rad + 0.5 * d_north / m
    m, n = radii(mid)
    lat1 = lat_rad + d_north / m
    lon1 = lon_rad + d_east / (n * math.cos(mid))
    if lon1 > math.pi:
        lon1 -= 2.0 * math.pi
    elif lon1 < -math.pi:
        lon1 += 2.0 * math.pi
    return lat1, lon1


def metres_per_degree(lat_deg: float) -> tuple[float, float]:
    """(north, east) metres per degree of latitude and of longitude at a latitude (deg)."""
    m, n = radii(math.radians(lat_deg))
    return m * math.pi / 180.0, n * math.cos(math.radians(lat_deg)) * math.pi / 180.0


def distance(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Geodesic distance (m) between two positions in degrees (geographiclib Inverse)."""
    return float(WGS84.Inverse(lat1, lon1, lat2, lon2)["s12"])
