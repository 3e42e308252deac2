/* The settings store: two alternating slots with a version, a sequence number and a CRC-32, the byte
 * format of firmware/settings.py (encode_slot, decode_slot, SettingsStore.load / save, the migration of
 * older versions) on ap_hal_nv_*. A save writes the slot not holding the newest valid copy: a power cut at
 * any moment leaves the other slot intact; at boot the newest valid slot wins; no valid slot gives the
 * defaults and ALARM_SETTINGS_CORRUPT. */
#include "ap_app_int.h"

static const struct { uint8_t size; uint8_t is_signed; } fields[AP_SET_N_FIELDS] = AP_SET_FIELD_ROWS;
static const uint8_t fields_in_version[AP_SET_VERSION + 1u] = AP_SET_FIELDS_IN_VERSION;
static const uint8_t bank_in_version[AP_SET_VERSION + 1u] = AP_SET_BANK_LEN_IN_VERSION;
static const int32_t defaults[AP_SET_N_FIELDS] = AP_SET_DEFAULTS;

static int8_t cur_slot = -1;
static uint32_t cur_seq;

void ap_settings_clear(void)
{
    cur_slot = -1;
    cur_seq = 0u;
}

/* CRC-32 (zlib, IEEE 802.3, reflected 0xEDB88320), four bits at a time: a 64-byte table */
uint32_t ap_crc32(const uint8_t *p, uint32_t n)
{
    static const uint32_t nibble[16] = {
        0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
        0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
    };
    uint32_t c = 0xFFFFFFFFu;
    uint32_t i;
    for (i = 0u; i < n; ++i) {
        c ^= p[i];
        c = (c >> 4) ^ nibble[c & 15u];
        c = (c >> 4) ^ nibble[c & 15u];
    }
    return ~c;
}

void ap_settings_defaults(ap_settings_t *s)
{
    static const char bank[] = AP_SET_DEFAULT_BANK;
    unsigned i;
    for (i = 0u; i < AP_SET_N_FIELDS; ++i) {
        s->v[i] = defaults[i];
    }
    for (i = 0u; i < AP_SET_BANK_MAX; ++i) {
        s->bank[i] = i < sizeof bank - 1u ? (uint8_t)bank[i] : 0u;
    }
}

static unsigned body_size(unsigned version)
{
    unsigned i, n = 0u;
    for (i = 0u; i < fields_in_version[version]; ++i) {
        n += fields[i].size;
    }
    return n + bank_in_version[version];
}

int ap_settings_encode_slot(const ap_settings_t *s, uint32_t seq, uint8_t *slot)
{
    unsigned i, k, pos = 10u, n = AP_SET_BANK_LEN;
    for (i = 0u; i < AP_SET_SLOT_SIZE; ++i) {
        slot[i] = 0xFFu;
    }
    /* the name cut at a character (Python: encode()[:n].decode("utf-8", "ignore")): a name loaded from an
     * older version's longer field may have a character across the cut */
    while (n > 0u && n < AP_SET_BANK_MAX && (s->bank[n] & 0xC0u) == 0x80u) {
        n--; /* the byte past the cut continues a character: the cut goes before its lead byte */
    }
    slot[0] = 'A';
    slot[1] = 'P';
    slot[2] = 'S';
    slot[3] = 'T';
    ap_put_u16(slot + 4, AP_SET_VERSION);
    ap_put_u32(slot + 6, seq);
    for (i = 0u; i < AP_SET_N_FIELDS; ++i) {
        uint32_t v = (uint32_t)s->v[i];
        for (k = 0u; k < fields[i].size; ++k) {
            slot[pos++] = (uint8_t)((v >> (8u * k)) & 0xFFu);
        }
    }
    for (i = 0u; i < AP_SET_BANK_LEN; ++i) {
        slot[pos++] = i < n ? s->bank[i] : 0u;
    }
    ap_put_u32(slot + pos, ap_crc32(slot, pos));
    return (int)(pos + 4u);
}

/* Python's bytes.decode("utf-8") (strict) on the name without its trailing NULs */
static int utf8_ok(const uint8_t *p, unsigned n)
{
    unsigned i = 0u;
    while (n > 0u && p[n - 1u] == 0u) {
        n--;
    }
    while (i < n) {
        uint8_t c = p[i];
        unsigned more;
        uint8_t lo = 0x80u, hi = 0xBFu;
        if (c < 0x80u) {
            i++;
            continue;
        }
        if (c >= 0xC2u && c <= 0xDFu) {
            more = 1u;
        } else if (c >= 0xE0u && c <= 0xEFu) {
            more = 2u;
            if (c == 0xE0u) {
                lo = 0xA0u;
            } else if (c == 0xEDu) {
                hi = 0x9Fu;
            }
        } else if (c >= 0xF0u && c <= 0xF4u) {
            more = 3u;
            if (c == 0xF0u) {
                lo = 0x90u;
            } else if (c == 0xF4u) {
                hi = 0x8Fu;
            }
        } else {
            return 0;
        }
        if (i + more >= n) {
            return 0; /* cut short */
        }
        if (p[i + 1u] < lo || p[i + 1u] > hi) {
            return 0;
        }
        {
            unsigned k;
            for (k = 2u; k <= more; ++k) {
                if (p[i + k] < 0x80u || p[i + k] > 0xBFu) {
                    return 0;
                }
            }
        }
        i += more + 1u;
    }
    return 1;
}

int ap_settings_decode_slot(const uint8_t *slot, ap_settings_t *s, uint32_t *seq)
{
    unsigned version, n_body, i, k, pos = 10u;
    if (slot[0] != 'A' || slot[1] != 'P' || slot[2] != 'S' || slot[3] != 'T') {
        return 0;
    }
    version = ap_get_u16(slot + 4);
    if (version < 1u || version > AP_SET_VERSION || fields_in_version[version] == 0u) {
        return 0;
    }
    n_body = 10u + body_size(version);
    if (n_body + 4u > AP_SET_SLOT_SIZE || ap_crc32(slot, n_body) != ap_get_u32(slot + n_body)) {
        return 0;
    }
    if (!utf8_ok(slot + n_body - bank_in_version[version], bank_in_version[version])) {
        return 0;
    }
    ap_settings_defaults(s);
    for (i = 0u; i < fields_in_version[version]; ++i) {
        uint32_t v = 0u;
        for (k = 0u; k < fields[i].size; ++k) {
            v |= (uint32_t)slot[pos++] << (8u * k);
        }
        if (fields[i].is_signed && fields[i].size == 2u) {
            s->v[i] = (int16_t)(uint16_t)v;
        } else {
            s->v[i] = (int32_t)v; /* the 32-bit rate of turn above 2^31 wraps, as the core's int32 would */
        }
    }
    for (i = 0u; i < AP_SET_BANK_MAX; ++i) {
        s->bank[i] = i < bank_in_version[version] ? slot[pos++] : 0u;
    }
    *seq = ap_get_u32(slot + 6);
    return 1;
}

static int newer(uint32_t a, uint32_t b) { return a != b && (uint32_t)(a - b) < 0x80000000u; }

int ap_settings_load(ap_settings_t *s)
{
    uint8_t raw[AP_SET_SLOT_SIZE];
    ap_settings_t got;
    uint32_t seq = 0u;
    int found = 0;
    uint8_t slot;
    cur_slot = -1;
    cur_seq = 0u;
    ap_settings_defaults(s);
    if (ap_hal_nv_size() < 2u * AP_SET_SLOT_SIZE) {
        return 1;
    }
    for (slot = 0u; slot < 2u; ++slot) {
        if (ap_hal_nv_read((uint16_t)(slot * AP_SET_SLOT_SIZE), raw, AP_SET_SLOT_SIZE) != 0) {
            continue;
        }
        if (!ap_settings_decode_slot(raw, &got, &seq)) {
            continue;
        }
        if (!found || newer(seq, cur_seq)) {
            *s = got;
            cur_slot = (int8_t)slot;
            cur_seq = seq;
            found = 1;
        }
    }
    return !found;
}

/* the field indexes of the runtime settings (firmware.settings.FIELDS) */
enum { F_RUDDER_LIMIT = 0, F_OFF_HEADING_LIMIT = 1, F_OFF_HEADING_DELAY = 2, F_ROT = 6, F_TURN_MODE = 12,
       F_RADIUS = 13, F_XTE_LIMIT = 14, F_LOOKAHEAD = 15 };

int ap_settings_save_from(ap_settings_t *s, const ap_outputs_t *out)
{
    uint8_t raw[AP_SET_SLOT_SIZE];
    ap_settings_t n = *s;
    uint8_t slot;
    unsigned i;
    int changed = 0;
    n.v[F_RUDDER_LIMIT] = out->rudder_limit;
    n.v[F_OFF_HEADING_LIMIT] = out->off_heading_limit;
    n.v[F_OFF_HEADING_DELAY] = out->off_heading_delay;
    n.v[F_ROT] = out->rot_preset;
    n.v[F_TURN_MODE] = out->turn_mode;
    n.v[F_RADIUS] = out->radius;
    n.v[F_XTE_LIMIT] = out->xte_limit;
    n.v[F_LOOKAHEAD] = out->lookahead;
    for (i = 0u; i < AP_SET_N_FIELDS; ++i) {
        changed |= n.v[i] != s->v[i];
    }
    if (!changed) {
        return 0;
    }
    *s = n;
    slot = cur_slot == 0 ? 1u : 0u;
    cur_seq = cur_seq + 1u;
    (void)ap_settings_encode_slot(s, cur_seq, raw);
    (void)ap_hal_nv_write((uint16_t)(slot * AP_SET_SLOT_SIZE), raw, AP_SET_SLOT_SIZE);
    cur_slot = (int8_t)slot;
    return 1;
}
