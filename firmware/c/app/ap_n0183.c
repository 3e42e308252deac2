/* NMEA 0183 heading and speed in (a second UART): the port of firmware/hal/n0183_in.py's sentence rules
 * (split_sentence: framing, checksum, length, printable ASCII; the address and the talker) and of its
 * sensor sentences HDT, THS, ROT, VHW, with firmware/hal/n0183_num.py's integer numbers (no strtod, no
 * floating point): the same wire values and the same counters (n0183.*, heading.*, rot.*, stw.*) as the
 * Python HAL. The lockstep tick marker $PSSTK,<sid> is read (a bad one counted n0183.fields) into the
 * markers the node's marker wait looks for (ap_app.c await_marker, with wait_marker). Commands (HTC, ACN)
 * and the plotter's XTE / APB / RMB over NMEA 0183 are not read here: counted n0183.unread. Built with
 * AP_N0183 = 1: the host test board (make app-lib, fuzz) and the mps2-an386 image (PIL_N0183, UART1); the
 * STM32F4 image leaves it out (its all-NMEA 2000 wiring). */
#include "ap_app_int.h"

#if AP_N0183

#define MAX_LEN 82u /* including CR LF */

uint8_t ap_n0183_markers[16];
uint8_t ap_n0183_n_markers;
#define MAX_FIELDS 20u
#define E4 10000
#define INT_DIGITS_MAX 9
#define HEADING_K62 UINT64_C(80489105089745809)
#define ROT_K62 UINT64_C(4292752271453109833)
#define ROT_E4_MAX 40000000
#define HEADING_FULL 62832

static const char talkers[] = AP_N0183_TALKERS; /* "AGAPBD...": two letters each */

enum { R_OK = 0, R_EMPTY, R_NAN, R_RANGE };

/* ---- numbers (n0183_num.py) ---- */

static int lower_eq(const char *s, unsigned n, const char *word)
{
    unsigned i;
    for (i = 0u; i < n; ++i) {
        char c = s[i];
        if (c >= 'A' && c <= 'Z') {
            c = (char)(c - 'A' + 'a');
        }
        if (word[i] == '\0' || c != word[i]) {
            return 0;
        }
    }
    return word[n] == '\0';
}

/* decimal_e4: the value in 1e-4 of a plain decimal, or a drop reason */
static int decimal_e4(const char *s, unsigned n, int64_t *v)
{
    unsigned i = 0u, nd = 0u, digits = 0u, kept = 0u;
    int neg = 0;
    int64_t ip = 0, fp = 0;
    if (n == 0u) {
        return R_EMPTY;
    }
    if (s[0] == '+' || s[0] == '-') {
        neg = s[0] == '-';
        i = 1u;
    }
    if (lower_eq(s + i, n - i, "nan") || lower_eq(s + i, n - i, "inf") || lower_eq(s + i, n - i, "infinity")) {
        return R_NAN;
    }
    while (i < n && s[i] >= '0' && s[i] <= '9') {
        int d = s[i] - '0';
        if (nd > 0u || d != 0) {
            nd++;
        }
        if (nd <= INT_DIGITS_MAX) {
            ip = ip * 10 + d;
        }
        digits++;
        i++;
    }
    if (i < n && s[i] == '.') {
        i++;
        while (i < n && s[i] >= '0' && s[i] <= '9') {
            if (kept < 4u) {
                fp = fp * 10 + (s[i] - '0');
                kept++;
            }
            digits++;
            i++;
        }
    }
    if (i != n || digits == 0u) {
        return R_EMPTY;
    }
    if (nd > INT_DIGITS_MAX) {
        return R_RANGE;
    }
    while (kept < 4u) {
        fp = fp * 10;
        kept++;
    }
    *v = neg ? -(ip * E4 + fp) : ip * E4 + fp;
    return R_OK;
}

/* round(m * k / 2^62), 0 <= m < 2^31, half up: k in two 31-bit halves */
static int64_t mul_k62_round(int64_t m, uint64_t k)
{
    uint64_t hi = (uint64_t)m * (k >> 31), lo = (uint64_t)m * (k & 0x7FFFFFFFu);
    return (int64_t)((hi + (lo >> 31) + (UINT64_C(1) << 30)) >> 31);
}

static int64_t div_round_even(int64_t num, int64_t den)
{
    int64_t q = num / den, r = num - q * den; /* num >= 0 */
    if (2 * r > den || (2 * r == den && (q & 1))) {
        q++;
    }
    return q;
}

/* ---- the sentence (split_sentence) ---- */

static int is_hex(char c) { return (c >= '0' && c <= '9') || (c >= 'A' && c <= 'F') || (c >= 'a' && c <= 'f'); }
static unsigned hex_val(char c) { return c <= '9' ? (unsigned)(c - '0') : (unsigned)((c | 0x20) - 'a' + 10); }

typedef struct {
    const char *p;
    unsigned n;
} field_t;

static int str_is(const field_t *f, const char *w)
{
    unsigned i;
    for (i = 0u; i < f->n; ++i) {
        if (w[i] == '\0' || f->p[i] != w[i]) {
            return 0;
        }
    }
    return w[f->n] == '\0';
}

/* the drop of a value by its reason: quantity 0 heading, 1 rot, 2 stw */
static void drop_reason(int q, int r)
{
    static const uint8_t ids[3][3] = {
        {AP_CNT_heading_empty, AP_CNT_heading_nan, AP_CNT_heading_range},
        {AP_CNT_rot_empty, AP_CNT_rot_nan, AP_CNT_rot_range},
        {AP_CNT_stw_empty, AP_CNT_stw_nan, AP_CNT_stw_range},
    };
    ap_app_counters[ids[q][r - 1]]++;
}

static void heading_of(const field_t *f)
{
    int64_t m = 0, raw;
    int r = decimal_e4(f->p, f->n, &m);
    if (r != R_OK) {
        drop_reason(0, r);
        return;
    }
    if (m < 0 || m > 360 * E4) {
        CNT(heading_range);
        return;
    }
    raw = mul_k62_round(m, HEADING_K62);
    ap_in_offer_heading((uint16_t)(raw >= HEADING_FULL ? raw - HEADING_FULL : raw));
}

void ap_n0183_line(const char *line, unsigned len)
{
    field_t f[MAX_FIELDS];
    unsigned nf = 0u, star = 0u, i, start;
    uint8_t x = 0u;
    int have_star = 0;
    while (len > 0u && (line[len - 1u] == '\r' || line[len - 1u] == '\n')) {
        len--;
    }
    if (len + 2u > MAX_LEN) {
        CNT(n0183_too_long);
        return;
    }
    if (len == 0u || line[0] != '$') {
        CNT(n0183_framing);
        return;
    }
    for (i = 1u; i < len; ++i) {
        if (line[i] == '*') {
            star = i;
            have_star = 1;
            break;
        }
    }
    if (!have_star) {
        CNT(n0183_no_checksum);
        return;
    }
    if (len != star + 3u || !is_hex(line[star + 1u]) || !is_hex(line[star + 2u])) {
        CNT(n0183_framing);
        return;
    }
    /* one pass: the characters checked and summed, the fields cut (used only once the sum is right) */
    start = 1u;
    for (i = 1u;; ++i) {
        char c = line[i];
        if (i == star || c == ',') {
            if (nf < MAX_FIELDS) {
                f[nf].p = line + start;
                f[nf].n = i - start;
            }
            nf++;
            start = i + 1u;
            if (i == star) {
                break;
            }
        }
        if (c < 0x20 || c > 0x7E || c == '$' || c == '!') {
            CNT(n0183_framing);
            return;
        }
        x = (uint8_t)(x ^ (uint8_t)c);
    }
    if (x != (uint8_t)((hex_val(line[star + 1u]) << 4) | hex_val(line[star + 2u]))) {
        CNT(n0183_checksum);
        return;
    }
    if (nf > MAX_FIELDS) {
        nf = MAX_FIELDS; /* an 82-character line has at most 40; the sensors' use at most 8 */
    }
    /* the address */
    if (str_is(&f[0], "PSSTK")) {
        unsigned k;
        if (nf < 2u || f[1].n == 0u || f[1].n > 9u) {
            CNT(n0183_fields);
            return;
        }
        for (k = 0u; k < f[1].n; ++k) {
            if (f[1].p[k] < '0' || f[1].p[k] > '9') {
                CNT(n0183_fields);
                return;
            }
        }
        {
            uint32_t v = 0u; /* n % 253 (the node's wait compares (n - sid) % 253) */
            for (k = 0u; k < f[1].n; ++k) {
                v = (v * 10u + (uint32_t)(f[1].p[k] - '0')) % 253u;
            }
            if (ap_n0183_n_markers == 16u) { /* a deque of 16: the oldest goes */
                for (k = 1u; k < 16u; ++k) {
                    ap_n0183_markers[k - 1u] = ap_n0183_markers[k];
                }
                ap_n0183_n_markers = 15u;
            }
            ap_n0183_markers[ap_n0183_n_markers++] = (uint8_t)v;
        }
        return; /* the tick marker (the node's marker wait in lockstep: ap_app.c) */
    }
    if (f[0].n != 5u) {
        CNT(n0183_address);
        return;
    }
    for (i = 0u; i < 5u; ++i) {
        if (f[0].p[i] < 'A' || f[0].p[i] > 'Z') {
            CNT(n0183_address);
            return;
        }
    }
    for (i = 0u; talkers[i] != '\0'; i += 2u) {
        if (talkers[i] == f[0].p[0] && talkers[i + 1u] == f[0].p[1]) {
            break;
        }
    }
    if (talkers[i] == '\0') {
        CNT(n0183_talker);
        return;
    }
    {
        field_t a = {f[0].p + 2, 3u};
        const field_t *v = f + 1; /* the data fields: v[0] .. v[nf - 2] */
        unsigned nv = nf - 1u;
        if (str_is(&a, "HDT") || str_is(&a, "THS")) {
            int ths = str_is(&a, "THS");
            if (nv < 2u) {
                CNT(n0183_fields);
            } else if (!str_is(&v[1], ths ? "A" : "T")) {
                if (ths) {
                    CNT(heading_status);
                } else {
                    CNT(heading_reference);
                }
            } else {
                heading_of(&v[0]);
            }
        } else if (str_is(&a, "ROT")) {
            int64_t m = 0, raw, mag;
            int r;
            if (nv < 2u) {
                CNT(n0183_fields);
                return;
            }
            if (!str_is(&v[1], "A")) {
                CNT(rot_status);
                return;
            }
            r = decimal_e4(v[0].p, v[0].n, &m);
            if (r != R_OK) {
                drop_reason(1, r);
                return;
            }
            mag = m < 0 ? -m : m;
            raw = mag > ROT_E4_MAX ? AP_HAL_ROT_MAX + 1 : mul_k62_round(mag, ROT_K62);
            if (raw > AP_HAL_ROT_MAX) {
                CNT(rot_range);
                return;
            }
            ap_in_offer_rot((int32_t)(m < 0 ? -raw : raw));
        } else if (str_is(&a, "VHW")) {
            int64_t m = 0, raw;
            int r, kmh = 0;
            if (nv < 5u) {
                CNT(n0183_fields);
                return;
            }
            r = decimal_e4(v[4].p, v[4].n, &m);
            if (r == R_EMPTY) { /* no knots: km/h */
                if (nv < 7u) {
                    CNT(n0183_fields);
                    return;
                }
                r = decimal_e4(v[6].p, v[6].n, &m);
                kmh = 1;
            }
            if (r != R_OK) {
                drop_reason(2, r);
                return;
            }
            if (m < 0 || m > (kmh ? 1200000 : 600000)) {
                CNT(stw_range);
                return;
            }
            raw = kmh ? div_round_even(m, 360) : div_round_even(m * 463, 90000);
            if (raw > AP_HAL_STW_MAX) {
                CNT(stw_range);
                return;
            }
            ap_in_offer_stw((uint16_t)raw);
        } else {
            CNT(n0183_unread); /* RMC, VTG, ... (the Python HAL's skipped); HTC, ACN, XTE, APB, RMB */
        }
    }
}

#else
typedef int ap_n0183_not_built; /* AP_N0183 0: no NMEA 0183 port in this image */
#endif
