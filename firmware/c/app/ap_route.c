/* The chart plotter's route (129285 Route/WP Information) and the next leg's bearing: the port of
 * firmware/hal/route.py (RouteTable, leg_bearing) and of firmware/hal/n2k_in.py _route / _next_leg,
 * statement for statement. Integers only (32 x 32 -> 64 bit products, flooring shifts), no libm: the
 * bearing is the same bit for bit on the host, on the Cortex-M4 and in the Python HAL.
 *
 * The table holds AP_ROUTE_MAX waypoints (id, latitude, longitude in 1e-7 deg as 129285 carries them); a
 * 129285 with Start RPS# 0 starts a new route; a waypoint "not available" is counted route.na, one beyond
 * ±90°/±180° route.range, a new one when the table is full route.full (dropped; the others stay); a
 * payload that does not decode as bus.n2k.pgns.decode_route_wp would changes nothing (n2k.undecodable). */
#include "ap_app_int.h"

#include "ap_fixed.h"

#define WP_ID_NA 0xFFFFu
#define POS_NA 0x7FFFFFFF
#define LAT_MAX 900000000
#define LON_MAX 1800000000
#define LON_FULL INT64_C(3600000000)
#define HEADING_FULL 62832

#define Q 30
#define ONE (INT64_C(1) << Q)
#define DEG7_K28 503056907u
#define CORDIC_ROUNDS 30
#define HALF_PI_Q30 INT64_C(1686629713)
#define QUARTER_PI_Q30 843314857u
#define TWO_PI_Q30 INT64_C(6746518852)
/* 1: the WGS-84 geodesic's bearing (N/M at the mean latitude), 0: the sphere's great circle (route.py
 * ELLIPSOID, the default: the bearing the node had in doubles, on which NAV's turns are tuned) */
#ifndef AP_ROUTE_ELLIPSOID
#define AP_ROUTE_ELLIPSOID 0
#endif
#define E2_Q30 7188036u
#define INV_1_E2_Q30 1080978304u
#define NORM_BITS 29

/* atan(2^-i) in Q30 rad for i < 10 (route.ATAN_Q30); from i = 10 on it rounds to 2^(30 - i) */
#define ATAN_TABLE 10
static const int32_t atan_q30[ATAN_TABLE] = {843314857, 497837829, 263043837, 133525159, 67021687,
                                             33543516,  16775851,  8388437,   4194283,   2097149};
static int32_t atan_at(int i) { return i < ATAN_TABLE ? atan_q30[i] : (int32_t)1 << (30 - i); }

static struct {
    uint8_t n;
    uint8_t unsorted; /* 0 while the ids held rise strictly (the plotter's: 0, 1, 2, ... in order) */
    uint16_t id[AP_ROUTE_MAX];
    int32_t lat[AP_ROUTE_MAX];
    int32_t lon[AP_ROUTE_MAX];
} route;

void ap_route_clear(void) { ap_zero(&route, sizeof route); }

/* ---- the bearing (route.py leg_bearing) ---- */

/* v / 2^n rounded half away from zero (route.rshift_round: sign and magnitude) */
static int64_t rsr(int64_t v, int n)
{
    int64_t h = INT64_C(1) << (n - 1);
    return v >= 0 ? (v + h) >> n : -((-v + h) >> n);
}

/* floor(x / 2^s) of an int32 (ap_asr64's rule) */
static int32_t asr32(int32_t x, int s) { return (int32_t)ap_asr64(x, s); }

/* atan2(y, x), Q30 rad, -pi..pi (0 for 0, 0), |x|, |y| < 2^41: CORDIC, vectoring mode, in int32 on the
 * vector scaled so that its larger component has NORM_BITS bits */
static int64_t atan2_q30(int64_t y64, int64_t x64)
{
    uint64_t m = (uint64_t)(x64 < 0 ? -x64 : x64) | (uint64_t)(y64 < 0 ? -y64 : y64);
    int64_t z = 0;
    int32_t x, y, nx, t;
    int i;
    if (m == 0u) {
        return 0;
    }
    while (m >= (UINT64_C(1) << NORM_BITS)) {
        x64 = ap_asr64(x64, 1);
        y64 = ap_asr64(y64, 1);
        m = m >> 1;
    }
    x = (int32_t)x64;
    y = (int32_t)y64;
    while (m < (UINT64_C(1) << (NORM_BITS - 1))) { /* products: << of a negative value is undefined */
        x = x * 2;
        y = y * 2;
        m = m * 2u;
    }
    if (x < 0) { /* into the right half-plane by a quarter turn */
        t = x;
        if (y > 0) {
            x = y;
            y = -t;
            z = HALF_PI_Q30;
        } else {
            x = -y;
            y = t;
            z = -HALF_PI_Q30;
        }
    }
    for (i = 0; i < CORDIC_ROUNDS; i++) {
        if (y > 0) {
            nx = x + asr32(y, i);
            y = y - asr32(x, i);
            z = z + atan_at(i);
        } else {
            nx = x - asr32(y, i);
            y = y + asr32(x, i);
            z = z - atan_at(i);
        }
        x = nx;
    }
    return z;
}

/* a * b >> s of two non-negative factors (a 32 x 32 -> 64 bit product) */
static uint32_t mulsh(uint32_t a, uint32_t b, int s) { return (uint32_t)(((uint64_t)a * b) >> s); }
#define mulq(a, b) mulsh((a), (b), Q)

/* sin(x) / x and cos(x) (Q30) from x^2 (Q30), |x| <= pi/2: the series to x^8, every term positive */
static void sinc_cos_q30(uint32_t x2, int32_t *sinc, int32_t *cosv)
{
    uint32_t t, u;
    t = mulq(x2, 2959u);
    t = mulq(x2, 213044u - t);
    t = mulq(x2, 8947849u - t);
    t = mulq(x2, 178956971u - t);
    u = mulq(x2, 26631u);
    u = mulq(x2, 1491308u - u);
    u = mulq(x2, 44739243u - u);
    u = mulq(x2, 536870912u - u);
    *sinc = (int32_t)(ONE - t);
    *cosv = u < ONE ? (int32_t)(ONE - u) : 0;
}

int ap_route_bearing(int32_t lat1, int32_t lon1, int32_t lat2, int32_t lon2, uint16_t *bearing)
{
    int64_t dlon64 = (int64_t)lon2 - lon1, sum_lat, a, raw, east, north, conv;
    int32_t dlat, dlon, sinc, sinc_h, cos_h, sinc_g, cos_g;
    uint32_t z, c, s, k, h, g;
    if (dlon64 > LON_MAX) {
        dlon64 = dlon64 - LON_FULL;
    } else if (dlon64 < -LON_MAX) {
        dlon64 = dlon64 + LON_FULL;
    }
    dlon = (int32_t)dlon64;
    dlat = (int32_t)((int64_t)lat2 - lat1); /* |lat| <= 90 deg: within int32 */
    if (dlat == 0 && dlon == 0) {
        return 0;
    }
    sum_lat = (int64_t)lat1 + lat2;
    /* |mean latitude| (1e-7 deg) in Q30 rad, 0..pi/2 */
    z = mulsh((uint32_t)((sum_lat < 0 ? -sum_lat : sum_lat) >> 1), DEG7_K28, 28);
    if (z <= QUARTER_PI_Q30) {
        sinc_cos_q30(mulq(z, z), &sinc, &cos_h);
        c = (uint32_t)cos_h;
        s = mulq(z, (uint32_t)sinc);
    } else { /* from the complement: the series stay within pi/4 */
        z = (uint32_t)HALF_PI_Q30 - z;
        sinc_cos_q30(mulq(z, z), &sinc, &cos_h);
        s = (uint32_t)cos_h;
        c = mulq(z, (uint32_t)sinc);
    }
#if AP_ROUTE_ELLIPSOID
    k = mulq(c, (uint32_t)(ONE - mulq(E2_Q30, mulq(s, s)))); /* cos(phi) (1 - e^2 sin^2 phi) */
    k = mulq(k, INV_1_E2_Q30);                               /* N cos(phi) / M */
#else
    k = c; /* the sphere (route.ELLIPSOID False) */
#endif
    /* half the differences in Q30 rad: h of longitude, g of latitude */
    h = mulsh((uint32_t)(dlon < 0 ? -dlon : dlon), DEG7_K28, 29);
    g = mulsh((uint32_t)(dlat < 0 ? -dlat : dlat), DEG7_K28, 29);
    sinc_cos_q30(mulq(h, h), &sinc_h, &cos_h);
    sinc_cos_q30(mulq(g, g), &sinc_g, &cos_g);
    /* Gauss's mid-latitude analogies (exact on the sphere; the east side scaled by N/M):
     *   tan((a1 + a2) / 2) = tan(h) k / sin(g),   tan((a2 - a1) / 2) = tan(h) sin(phi_m) / cos(g) */
    east = rsr((int64_t)dlon * mulq(k, (uint32_t)sinc_h), Q - 8); /* 1/256 of 1e-7 deg of latitude */
    north = rsr((int64_t)dlat * mulq((uint32_t)sinc_g, (uint32_t)cos_h), Q - 8);
    if (east == 0 && north == 0) {
        return 0;
    }
    conv = mulq(mulq(h, (uint32_t)sinc_h), s); /* sin(h) sin(phi_m), |.| */
    if ((dlon < 0) != (sum_lat < 0)) {
        conv = -conv;
    }
    a = atan2_q30(east, north) - atan2_q30(conv, mulq((uint32_t)cos_h, (uint32_t)cos_g));
    if (a < 0) { /* each angle within -pi..pi: their difference within one turn of 0..2 pi */
        a = a + TWO_PI_Q30;
    } else if (a >= TWO_PI_Q30) {
        a = a - TWO_PI_Q30;
    }
    raw = (a * 10000 + (INT64_C(1) << (Q - 1))) >> Q;
    if (raw >= HEADING_FULL) {
        raw = raw - HEADING_FULL;
    }
    *bearing = (uint16_t)raw;
    return 1;
}

/* ---- the table (route.py RouteTable) ---- */

/* the index of waypoint `id`, -1 when the table has none; ids are unique in the table. Without a search
 * for the plotter's routes: its waypoint ids are their places in the route, so waypoint `id` is at index
 * `id` of a table filled in order, and while the ids rise strictly one above the last is not held. */
static int find(uint32_t id)
{
    unsigned i;
    if (id < route.n && route.id[id] == id) {
        return (int)id;
    }
    if (!route.unsorted && (route.n == 0u || id > route.id[route.n - 1u])) {
        return -1;
    }
    for (i = 0u; i < route.n; ++i) {
        if (route.id[i] == id) {
            return (int)i;
        }
    }
    return -1;
}

/* 0 when the waypoint is new and the table is full */
static int put(uint16_t id, int32_t lat, int32_t lon)
{
    unsigned n = route.n;
    /* the next of a rising route (the plotter's) is new: appended without find() */
    int i = (!route.unsorted && (n == 0u || id > route.id[n - 1u])) ? -1 : find(id);
    if (i < 0) {
        if (route.n >= AP_ROUTE_MAX) {
            return 0;
        }
        if (route.n > 0u && id <= route.id[route.n - 1u]) {
            route.unsorted = 1u;
        }
        i = (int)route.n++;
        route.id[i] = id;
    }
    route.lat[i] = lat;
    route.lon[i] = lon;
    return 1;
}

uint16_t ap_route_next_leg(uint32_t dest)
{
    int a, b;
    uint16_t brg;
    if (dest >= WP_ID_NA) { /* no waypoint has that id (nor dest + 1) */
        return AP_ROUTE_NO_LEG;
    }
    a = find(dest);
    b = find(dest + 1u);
    if (a < 0 || b < 0 || !ap_route_bearing(route.lat[a], route.lon[a], route.lat[b], route.lon[b], &brg)) {
        return AP_ROUTE_NO_LEG;
    }
    return brg;
}

/* ---- 129285 (n2k_in.py _route on bus.n2k.pgns.decode_route_wp) ---- */

/* a STRING_LAU at p[i]: the index after it, -1 when it is cut short or its control byte is not 0 or 1 */
static long lau_end(const uint8_t *p, uint16_t n, long i)
{
    unsigned len;
    if (i + 2 > (long)n) {
        return -1;
    }
    len = p[i];
    if (len < 2u || i + (long)len > (long)n || p[i + 1] > 1u) {
        return -1;
    }
    return i + (long)len;
}

/* the index after the waypoints when the payload decodes as decode_route_wp would, else -1 (a string cut
 * short or with a bad control byte, fewer bytes than nItems waypoints): lau_end's checks and the position's
 * 8 bytes in one test a waypoint */
static long wps_end(const uint8_t *p, uint16_t n, uint32_t items)
{
    long i = lau_end(p, n, 9);
    uint32_t k;
    if (i < 0) {
        return -1;
    }
    i += 1; /* reserved */
    for (k = 0u; k < items; ++k) {
        long len;
        if (i + 4 > (long)n) { /* the id, the name's length and control bytes */
            return -1;
        }
        len = p[i + 2];
        if (len < 2 || p[i + 3] > 1u || i + 2 + len + 8 > (long)n) {
            return -1;
        }
        i += 2 + len + 8;
    }
    return i;
}

/* the payload decoded first (nothing changes when it does not), then the waypoints applied in order */
void ap_route_feed(const uint8_t *p, uint16_t n)
{
    uint32_t items = ap_get_u16(p + 2), k;
    long i;
    if (items == 0xFFFFu) {
        items = 0u;
    }
    if (wps_end(p, n, items) < 0) {
        CNT(n2k_undecodable);
        return;
    }
    if (ap_get_u16(p) == 0u) {
        route.n = 0u; /* Start RPS# 0: a new route */
        route.unsorted = 0u;
    }
    i = lau_end(p, n, 9) + 1; /* the name, the reserved byte */
    for (k = 0u; k < items; ++k) {
        uint16_t id = ap_get_u16(p + i);
        int32_t lat, lon;
        i += 2 + (long)p[i + 2]; /* the name (checked above: within the payload) */
        lat = (int32_t)ap_get_u32(p + i);
        lon = (int32_t)ap_get_u32(p + i + 4);
        i += 8;
        if (id == WP_ID_NA || lat == POS_NA || lon == POS_NA) {
            CNT(route_na);
        } else if (lat < -LAT_MAX || lat > LAT_MAX || lon < -LON_MAX || lon > LON_MAX) {
            CNT(route_range);
        } else if (!put(id, lat, lon)) {
            CNT(route_full);
        }
    }
    CNT(acc_route);
}
