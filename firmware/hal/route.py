"""The chart plotter's route (129285 Route/WP Information) and the next leg's bearing, in integers.

The HAL keeps the route's waypoints as 129285 carries them (id -> latitude, longitude in 1e-7 degrees) in a
table of `ROUTE_MAX` (32) waypoints, and gives the core the bearing of the leg after the destination
(`Inputs.bnx`, 0.0001 rad true) when it holds both ends. The C node (`firmware/c/app/ap_route.c`) runs the
same functions statement for statement: integer arithmetic only (int64 products, flooring shifts), so the
Python HAL and the C node on the host and on the Cortex-M4 give the same bearing bit for bit (no libm,
whose sin/atan2 differ between glibc and newlib).

The table (`RouteTable`): a 129285 whose Start RPS# is 0 starts a new route (the table is cleared); each
waypoint with an id and a position is stored (a known id: its position replaced); a waypoint with the id or
a position "not available" is dropped and counted (`route.na`), one outside ±90°/±180° too (`route.range`),
and a new id when the table is full (`route.full`: the route is longer than 32 waypoints; the ones already
held stay). A payload that does not decode (`bus.n2k.pgns.decode_route_wp`) changes nothing
(`n2k.undecodable`).

The bearing (`leg_bearing`): Gauss's mid-latitude analogies, exact on a sphere: with h = dlon / 2,
g = dlat / 2 and phi_m the mean latitude,

    tan((a1 + a2) / 2) = tan(h) cos(phi_m) / sin(g),   tan((a2 - a1) / 2) = tan(h) sin(phi_m) / cos(g),

a1 = the first minus half the second. sin and cos by their series to x**8 within pi/2 (phi_m's within
pi/4, from the complement), the angles by CORDIC in vectoring mode (30 rounds, int32, Q30 radians).
By default (`ELLIPSOID` False) the sphere's great circle: the bearing the HAL had in doubles (equal on all
but rounding ties of one unit), up to 34e-4 rad from geographiclib's WGS-84 azimuth for legs of 0.1-500 km
between 85° S and N; with `ellipsoid=True` the east side is scaled by the ellipsoid's N/M at phi_m
((1 - e^2 sin^2 phi) / (1 - e^2)) and the bearing is within 0.53e-4 rad of the geodesic (the output's
rounding is 0.5e-4; `tests/firmware/test_route_bearing.py`).
"""

from __future__ import annotations

from collections.abc import Iterator

ROUTE_MAX = 32  #: waypoints the table holds (C: AP_ROUTE_MAX)
WP_ID_NA = 0xFFFF
LAT_MAX = 900_000_000  #: 90 degrees in 1e-7 deg
LON_MAX = 1_800_000_000
LON_FULL = 3_600_000_000
HEADING_FULL = 62832

Q = 30
ONE = 1 << Q
#: 1e-7 degrees -> Q30 radians: u * DEG7_K28 >> 28 (pi / 1.8e9 * 2**58, rounded)
DEG7_K28 = 503_056_907
CORDIC_ROUNDS = 30
#: atan(2**-i) in Q30 radians, rounded
ATAN_Q30 = (843314857, 497837829, 263043837, 133525159, 67021687, 33543516, 16775851, 8388437, 4194283,
            2097149, 1048576, 524288, 262144, 131072, 65536, 32768, 16384, 8192, 4096, 2048, 1024, 512, 256,
            128, 64, 32, 16, 8, 4, 2)
HALF_PI_Q30 = 1_686_629_713
QUARTER_PI_Q30 = 843_314_857
TWO_PI_Q30 = 6_746_518_852
#: WGS-84: e^2 = f (2 - f), f = 1/298.257223563; Q30 of e^2 and of 1 / (1 - e^2), rounded (the ellipsoid's
#: N/M at the mean latitude, `ellipsoid=True`; C: AP_ROUTE_ELLIPSOID 1)
E2_Q30 = 7_188_036
INV_1_E2_Q30 = 1_080_978_304
NORM_BITS = 29  #: the vector's larger component scaled into [2**28, 2**29) before vectoring


def rshift_round(v: int, n: int) -> int:
    """v / 2**n rounded half away from zero (C: ap_rt_rsr, sign and magnitude: no shift of a negative)."""
    h = 1 << (n - 1)
    if v >= 0:
        return (v + h) >> n
    return -((-v + h) >> n)


def atan2_q30(y: int, x: int) -> int:
    """atan2(y, x) in Q30 radians, -pi..pi (0 for 0, 0), for |x|, |y| < 2**41: CORDIC, vectoring mode, on
    the vector scaled so that its larger component has NORM_BITS bits (int32 rounds in C)."""
    m = max(abs(x), abs(y))
    if m == 0:
        return 0
    while m >= (1 << NORM_BITS):  # down by flooring shifts (C: ap_asr64)
        x = x >> 1
        y = y >> 1
        m = m >> 1
    while m < (1 << (NORM_BITS - 1)):  # up by products (C leaves << of a negative value undefined)
        x = x * 2
        y = y * 2
        m = m * 2
    z = 0
    if x < 0:  # into the right half-plane by a quarter turn
        if y > 0:
            x, y, z = y, -x, HALF_PI_Q30
        else:
            x, y, z = -y, x, -HALF_PI_Q30
    i = 0
    while i < CORDIC_ROUNDS:
        if y > 0:
            nx = x + (y >> i)
            y = y - (x >> i)
            z = z + ATAN_Q30[i]
        else:
            nx = x - (y >> i)
            y = y + (x >> i)
            z = z - ATAN_Q30[i]
        x = nx
        i = i + 1
    return z


def sinc_cos_q30(x2: int) -> tuple[int, int]:
    """sin(x) / x and cos(x) (Q30) from x**2 (Q30), |x| <= pi/2: their series to x**8 (Horner, every
    intermediate positive: the same in C's truncating and Python's flooring arithmetic)."""
    t = (x2 * 2959) >> Q  # 1/9!
    t = (x2 * (213044 - t)) >> Q  # 1/7!
    t = (x2 * (8947849 - t)) >> Q  # 1/5!
    t = (x2 * (178956971 - t)) >> Q  # 1/3!
    u = (x2 * 26631) >> Q  # 1/8!
    u = (x2 * (1491308 - u)) >> Q  # 1/6!
    u = (x2 * (44739243 - u)) >> Q  # 1/4!
    u = (x2 * (536870912 - u)) >> Q  # 1/2!
    c = ONE - u
    return ONE - t, (c if c > 0 else 0)


#: the HAL's bearing: the sphere's great circle (False, the bearing the node had in doubles: the NAV mode's
#: turns are tuned on it) or the WGS-84 geodesic's (True)
ELLIPSOID = False


def leg_bearing(lat1: int, lon1: int, lat2: int, lon2: int, ellipsoid: bool = ELLIPSOID) -> int | None:
    """The initial bearing (0.0001 rad true, 0..62831) of the leg from waypoint 1 to waypoint 2, their
    positions in 1e-7 degrees (within ±90° / ±180°); None for the same position. `ellipsoid`: the east side
    scaled by the WGS-84 ellipsoid's N/M (the geodesic's bearing), else the sphere's great circle."""
    dlat = lat2 - lat1
    dlon = lon2 - lon1
    if dlon > LON_MAX:
        dlon = dlon - LON_FULL
    elif dlon < -LON_MAX:
        dlon = dlon + LON_FULL
    if dlat == 0 and dlon == 0:
        return None
    sum_lat = lat1 + lat2
    phi = (-sum_lat if sum_lat < 0 else sum_lat) >> 1  # |mean latitude|, 1e-7 deg
    z = (phi * DEG7_K28) >> 28  # Q30 rad, 0..pi/2
    if z <= QUARTER_PI_Q30:
        sinc, c = sinc_cos_q30((z * z) >> Q)
        s = (z * sinc) >> Q
    else:  # from the complement: the series stay within pi/4
        z = HALF_PI_Q30 - z
        sinc, s = sinc_cos_q30((z * z) >> Q)
        c = (z * sinc) >> Q
    k = c
    if ellipsoid:
        k = (c * (ONE - ((E2_Q30 * ((s * s) >> Q)) >> Q))) >> Q  # cos(phi) (1 - e^2 sin^2 phi)
        k = (k * INV_1_E2_Q30) >> Q  # N cos(phi) / M
    # half the differences in Q30 rad: h of longitude, g of latitude (|h|, |g| <= pi/2)
    h = ((-dlon if dlon < 0 else dlon) * DEG7_K28) >> 29
    g = ((-dlat if dlat < 0 else dlat) * DEG7_K28) >> 29
    sinc_h, cos_h = sinc_cos_q30((h * h) >> Q)
    sinc_g, cos_g = sinc_cos_q30((g * g) >> Q)
    # Gauss's mid-latitude analogies (exact on the sphere; the east side scaled by N/M):
    #   tan((a1 + a2) / 2) = tan(h) k / sin(g),   tan((a2 - a1) / 2) = tan(h) sin(phi_m) / cos(g)
    east = rshift_round(dlon * ((k * sinc_h) >> Q), Q - 8)  # 1/256 of 1e-7 deg of latitude
    north = rshift_round(dlat * ((sinc_g * cos_h) >> Q), Q - 8)
    if east == 0 and north == 0:
        return None
    conv = ((((h * sinc_h) >> Q) * s) >> Q)  # sin(h) sin(phi_m), |.|
    if (dlon < 0) != (sum_lat < 0):
        conv = -conv
    a = atan2_q30(east, north) - atan2_q30(conv, (cos_h * cos_g) >> Q)
    if a < 0:  # each angle within -pi..pi: their difference within one turn of 0..2 pi
        a = a + TWO_PI_Q30
    elif a >= TWO_PI_Q30:
        a = a - TWO_PI_Q30
    raw = (a * 10000 + (1 << (Q - 1))) >> Q
    if raw >= HEADING_FULL:
        raw = raw - HEADING_FULL
    return raw


def position_ok(lat: int, lon: int) -> bool:
    return -LAT_MAX <= lat <= LAT_MAX and -LON_MAX <= lon <= LON_MAX


class RouteTable:
    """The route's waypoints, at most ROUTE_MAX: id -> (latitude, longitude) in 1e-7 deg."""

    def __init__(self) -> None:
        self.points: dict[int, tuple[int, int]] = {}

    def clear(self) -> None:
        self.points.clear()

    def put(self, wp_id: int, lat: int, lon: int) -> bool:
        """Store a waypoint; False when it is new and the table is full (not stored)."""
        if wp_id not in self.points and len(self.points) >= ROUTE_MAX:
            return False
        self.points[wp_id] = (lat, lon)
        return True

    def next_leg(self, dest: int) -> int | None:
        """The bearing of the leg from waypoint `dest` to `dest + 1`, when the table holds both."""
        a = self.points.get(dest)
        b = self.points.get(dest + 1)
        if a is None or b is None:
            return None
        return leg_bearing(a[0], a[1], b[0], b[1])

    def __contains__(self, wp_id: object) -> bool:
        return wp_id in self.points

    def __iter__(self) -> Iterator[int]:
        return iter(self.points)

    def __len__(self) -> int:
        return len(self.points)
