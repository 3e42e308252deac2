/* Internals shared by the application's files (not for the board). */
#ifndef AP_APP_INT_H
#define AP_APP_INT_H

#include <stddef.h>
#include <stdint.h>

#include "ap_app.h"
#include "ap_app_tables.h"

#define CNT(id) (ap_app_counters[AP_CNT_##id]++)

#define AP_GLOBAL 255u
#define AP_NULL_ADDR 254u
#define AP_MAX_ADDRESS 251u

#define PGN_ISO_ACK 59392u
#define PGN_ISO_REQUEST 59904u
#define PGN_ADDRESS_CLAIM 60928u
#define PGN_TIME 126992u
#define PGN_HEARTBEAT 126993u
#define PGN_PRODUCT_INFO 126996u
#define PGN_PGN_LIST 126464u
#define PGN_HTC 127237u
#define PGN_RUDDER 127245u
#define PGN_HEADING 127250u
#define PGN_ROT 127251u
#define PGN_SPEED 128259u
#define PGN_XTE 129283u
#define PGN_NAV 129284u
#define PGN_ROUTE 129285u
#define PGN_STATUS_EXT 65300u
#define PGN_COMMAND 65301u
#define PGN_ALARMS 65302u

/* zero a record (the application's own, no libc) */
static inline void ap_zero(void *p, size_t n)
{
    uint8_t *b = (uint8_t *)p;
    while (n--) {
        *b++ = 0u;
    }
}

/* power-on state of each part (ap_app_boot starts from it: a boot is a power-on, also on the host) */
void ap_n2k_clear(void);
void ap_in_clear(void);
void ap_settings_clear(void);

/* little-endian field access on payloads */
static inline uint32_t ap_get_bits(const uint8_t *p, unsigned off, unsigned bits)
{
    uint32_t v = 0u;
    unsigned i;
    for (i = 0u; i < bits; ++i) {
        unsigned b = off + i;
        v |= (uint32_t)((p[b >> 3] >> (b & 7u)) & 1u) << i;
    }
    return v;
}
static inline uint16_t ap_get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline int16_t ap_get_s16(const uint8_t *p) { return (int16_t)ap_get_u16(p); }
static inline uint32_t ap_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static inline void ap_put_u16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
}
static inline void ap_put_u32(uint8_t *p, uint32_t v)
{
    ap_put_u16(p, v & 0xFFFFu);
    ap_put_u16(p + 2, v >> 16);
}

/* ---- ap_n2k.c: the NMEA 2000 node (bus/n2k/node.py, claim.py, fastpacket.py) ---- */

/* a data message handed up (fast packets reassembled): the HAL reads at most 20 bytes of one (127237's
 * fields end at byte 17, 129284's the HAL keeps at byte 16); 129285 is taken whole as it arrives
 * (ap_route_feed), and a 129284 gets the next leg's bearing from the route as it is at its arrival (bnx),
 * so that the route and the navigation data meet in the order sent, as in the Python HAL */
#define AP_MSG_MAX 20u
typedef struct {
    uint32_t pgn;
    uint16_t bnx; /* 129284: the next leg's bearing (0.0001 rad), AP_ROUTE_NO_LEG when not known */
    uint8_t src;
    uint8_t len;
    uint8_t data[AP_MSG_MAX];
} ap_msg_t;

/* the address table: address -> NAME of the other nodes whose claims were seen */
#define AP_NAMES_MAX 16u
typedef struct {
    uint8_t used;
    uint8_t addr;
    uint64_t name;
} ap_name_entry_t;
extern ap_name_entry_t ap_names[AP_NAMES_MAX];
/* the NAME claimed at `addr`, 1 if known */
int ap_name_at(uint8_t addr, uint64_t *name);

/* the node's clock (seconds, a double as the Python node's: lockstep time is date * 86400 + time * 1e-4,
 * compared with the same float operations so that claims, heartbeats and timeouts fall on the same tick) */
extern double ap_now;

void ap_n2k_init(uint64_t name, uint8_t preferred_address);
void ap_n2k_start(void);
void ap_n2k_tick(void);
/* one received frame; a completed data message for the HAL is written to *msg (returns 1) */
int ap_n2k_on_frame(const ap_can_frame_t *f, ap_msg_t *msg);
/* send_payload: 1 sent; 0 blocked (not claimed) or failed */
int ap_n2k_send_payload(uint32_t pgn, const uint8_t *payload, uint16_t len, uint8_t prio);
int ap_n2k_request(uint32_t pgn);
uint8_t ap_n2k_address(void);
uint8_t ap_n2k_claimed(void);

/* ---- ap_hal_in.c: firmware/hal n2k_in.py + inputs.py + accept.py ---- */
void ap_in_init(const ap_app_params_t *params);
void ap_in_feed(const ap_msg_t *m);
void ap_in_fill(ap_inputs_t *in);
uint16_t ap_in_heading(void);
extern uint8_t ap_in_unknown_source;

/* the latch's offers of a valid sample (NMEA 0183 in: ap_n0183.c) */
void ap_in_offer_heading(uint16_t h);
void ap_in_offer_rot(int32_t r);
void ap_in_offer_stw(uint16_t v);

/* ---- ap_n0183.c: firmware/hal/n0183_in.py (the sensor sentences) ---- */
void ap_n0183_line(const char *line, unsigned len);
/* the lockstep tick markers read lately ($PSSTK,<n>: n % 253, oldest first, the last 16: n0183_in.markers) */
extern uint8_t ap_n0183_markers[16];
extern uint8_t ap_n0183_n_markers;

/* ---- ap_route.c: firmware/hal/route.py (the route from 129285, the next leg's bearing) ---- */
#define AP_ROUTE_NO_LEG 0xFFFFu
void ap_route_clear(void);
/* a whole 129285 payload (at least its 9 fixed bytes) */
void ap_route_feed(const uint8_t *p, uint16_t n);
/* the bearing of the leg from waypoint dest to dest + 1, AP_ROUTE_NO_LEG when the table lacks one */
uint16_t ap_route_next_leg(uint32_t dest);
/* the initial bearing (0.0001 rad, 0..62831) of the leg between two positions (1e-7 deg); 0: the same point */
int ap_route_bearing(int32_t lat1, int32_t lon1, int32_t lat2, int32_t lon2, uint16_t *bearing);

/* ---- ap_settings.c: firmware/settings.py ---- */
typedef struct {
    int32_t v[AP_SET_N_FIELDS];
    uint8_t bank[AP_SET_BANK_MAX]; /* the longest of any version's (24 up to version 4, 20 in 5) */
} ap_settings_t;
/* 1 when no valid slot was found (the defaults are in *s) */
int ap_settings_load(ap_settings_t *s);
void ap_settings_defaults(ap_settings_t *s);
/* save_from(out): writes the other slot if a runtime setting changed; 1 if written */
int ap_settings_save_from(ap_settings_t *s, const ap_outputs_t *out);
uint32_t ap_crc32(const uint8_t *p, uint32_t n);
int ap_settings_encode_slot(const ap_settings_t *s, uint32_t seq, uint8_t *slot);
int ap_settings_decode_slot(const uint8_t *slot, ap_settings_t *s, uint32_t *seq);

#endif
