/* The NMEA 2000 node: address claim with contention (bus/n2k/claim.py AddressClaimer), fast packet out
 * (FastPacketSender) and in (Reassembler, strict, every discard counted), ISO request 59904 answered
 * (60928, 126996, 126464) or NAK'd (59392), heartbeat 126993, the PGN list; a port of bus/n2k/node.py
 * N2kNode on ap_hal_can_*, statement for statement, with its counters. */
#include <string.h>

#include "ap_app_int.h"

#define CLAIM_WAIT 0.25
#define HEARTBEAT_INTERVAL 60.0
#define FP_TIMEOUT 0.75
#define FP_MAX_PAYLOAD 223u
#define FP_SLOTS 4u
#define TX_PGNS_MAX 16u

enum { ST_IDLE, ST_CLAIMING, ST_CLAIMED, ST_CANNOT };

double ap_now;
ap_name_entry_t ap_names[AP_NAMES_MAX];

static uint64_t my_name;
static uint8_t preferred;
static uint8_t address;
static uint8_t state;
static double t_claim;
static uint8_t started;
static uint8_t ticked_valid;
static double t_ticked;
static uint8_t hb_valid;
static double t_heartbeat;
static uint8_t hb_seq;
static uint32_t tx_pgns[TX_PGNS_MAX];
static uint8_t n_tx_pgns;
static uint8_t seq_htc, seq_info, seq_list, seq_other;

typedef struct {
    uint8_t used;
    uint8_t src;
    uint8_t seq;
    uint8_t length;
    uint8_t nframes;
    uint8_t next_frame;
    uint32_t pgn;
    double t_last;
    uint8_t data[6u + 31u * 7u];
} fp_partial_t;
static fp_partial_t fp[FP_SLOTS];
/* the slot the last fast-packet frame went on into (its message not complete), that frame's identifier and
 * the first byte the message's next frame has (sequence | counter): that frame takes ap_n2k_on_frame's short
 * path (fp_next_frame). Let go (p = 0) when a slot is, and when the node's address or its claim's idleness
 * changes (claim(), the address given up, init, clear): the own-frame and destination checks the last
 * frame passed then hold for the next. */
static struct {
    fp_partial_t *p;
    uint32_t id;
    uint8_t d0;
} fp_next;

static const struct { uint32_t pgn; uint16_t len; uint8_t fast; } pgn_rows[AP_N_PGNS] = AP_PGN_ROWS;
static const uint32_t fast_extra[AP_N_FAST_EXTRA] = AP_FAST_EXTRA;
static const uint8_t product_info[AP_PRODUCT_INFO_LEN] = AP_PRODUCT_INFO;

void ap_n2k_clear(void)
{
    ap_now = 0.0;
    ap_zero(ap_names, sizeof ap_names);
    my_name = 0u;
    preferred = address = state = 0u;
    t_claim = t_ticked = t_heartbeat = 0.0;
    started = ticked_valid = hb_valid = hb_seq = 0u;
    ap_zero(tx_pgns, sizeof tx_pgns);
    n_tx_pgns = 0u;
    seq_htc = seq_info = seq_list = seq_other = 0u;
    ap_zero(fp, sizeof fp);
    ap_zero(&fp_next, sizeof fp_next);
}

uint8_t ap_n2k_address(void) { return address; }
uint8_t ap_n2k_claimed(void) { return (uint8_t)(state == ST_CLAIMED); }

/* the row of `pgn` in the table, -1 if it has none: a binary search (firmware/hal/c_tables.py writes the
 * rows sorted by PGN) */
static struct { uint32_t pgn; int row; } row_cache = {0xFFFFFFFFu, -1}; /* the last PGN looked up */

static int pgn_row(uint32_t pgn)
{
    unsigned lo = 0u, hi = AP_N_PGNS;
    if (pgn == row_cache.pgn) { /* a burst of one PGN (129285's fast packets): the search once */
        return row_cache.row;
    }
    row_cache.pgn = pgn;
    while (lo < hi) {
        unsigned mid = (lo + hi) / 2u;
        if (pgn_rows[mid].pgn < pgn) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    row_cache.row = lo < AP_N_PGNS && pgn_rows[lo].pgn == pgn ? (int)lo : -1;
    return row_cache.row;
}

static int pgn_length_at(int row) { return row >= 0 ? (int)pgn_rows[row].len : -1; }

/* FAST_PACKET_PGNS: the proprietary fast range, the few without a layout, then the table's flag */
static int is_fast_at(uint32_t pgn, int row)
{
    unsigned i;
    if (pgn >= AP_FAST_RANGE_LO && pgn <= AP_FAST_RANGE_HI) {
        return 1;
    }
    if (row >= 0) {
        return pgn_rows[row].fast;
    }
    for (i = 0u; i < AP_N_FAST_EXTRA; ++i) {
        if (fast_extra[i] == pgn) {
            return 1;
        }
    }
    return 0;
}

static int is_fast(uint32_t pgn) { return is_fast_at(pgn, pgn_row(pgn)); }

static void tx_pgn_add(uint32_t pgn)
{
    unsigned i, j;
    for (i = 0u; i < n_tx_pgns; ++i) {
        if (tx_pgns[i] == pgn) {
            return;
        }
        if (tx_pgns[i] > pgn) {
            break;
        }
    }
    if (n_tx_pgns >= TX_PGNS_MAX) {
        return;
    }
    for (j = n_tx_pgns; j > i; --j) {
        tx_pgns[j] = tx_pgns[j - 1u];
    }
    tx_pgns[i] = pgn;
    n_tx_pgns++;
}

/* ---- the address table ---- */

int ap_name_at(uint8_t addr, uint64_t *name)
{
    unsigned i;
    for (i = 0u; i < AP_NAMES_MAX; ++i) {
        if (ap_names[i].used && ap_names[i].addr == addr) {
            *name = ap_names[i].name;
            return 1;
        }
    }
    return 0;
}

static void names_del_addr(uint8_t addr)
{
    unsigned i;
    for (i = 0u; i < AP_NAMES_MAX; ++i) {
        if (ap_names[i].used && ap_names[i].addr == addr) {
            ap_names[i].used = 0u;
        }
    }
}

static void names_set(uint8_t addr, uint64_t name)
{
    unsigned i, free_i = AP_NAMES_MAX;
    for (i = 0u; i < AP_NAMES_MAX; ++i) {
        if (ap_names[i].used && ap_names[i].addr == addr) {
            ap_names[i].name = name;
            return;
        }
        if (!ap_names[i].used && free_i == AP_NAMES_MAX) {
            free_i = i;
        }
    }
    if (free_i == AP_NAMES_MAX) {
        CNT(names_full); /* more nodes than the table holds: this claim is not remembered */
        return;
    }
    ap_names[free_i].used = 1u;
    ap_names[free_i].addr = addr;
    ap_names[free_i].name = name;
}

/* ---- frames out ---- */

static uint32_t compose(uint8_t prio, uint32_t pgn, uint8_t src, uint8_t dst)
{
    if (((pgn >> 8) & 0xFFu) < 240u) {
        return ((uint32_t)prio << 26) | (((pgn & 0x3FF00u) | dst) << 8) | src;
    }
    return ((uint32_t)prio << 26) | ((pgn & 0x3FFFFu) << 8) | src;
}

static int send_frame(uint8_t prio, uint32_t pgn, uint8_t src, uint8_t dst, const uint8_t *data, uint8_t len)
{
    ap_can_frame_t f;
    uint8_t i;
    f.id = compose(prio, pgn, src, dst);
    f.len = len;
    for (i = 0u; i < 8u; ++i) {
        f.data[i] = i < len ? data[i] : 0u;
    }
    if (ap_hal_can_send(&f) != 0) {
        CNT(tx_errors);
        return 0;
    }
    CNT(tx_frames);
    return 1;
}

static uint8_t *fp_seq_of(uint32_t pgn)
{
    if (pgn == PGN_HTC) {
        return &seq_htc;
    }
    if (pgn == PGN_PRODUCT_INFO) {
        return &seq_info;
    }
    if (pgn == PGN_PGN_LIST) {
        return &seq_list;
    }
    return &seq_other; /* the node sends no other fast packet */
}

static int send_payload_raw(uint32_t pgn, const uint8_t *payload, uint16_t n, uint8_t dst, uint8_t prio)
{
    int ok = 1;
    if (is_fast(pgn)) {
        uint8_t *sq = fp_seq_of(pgn);
        uint8_t s = (uint8_t)(*sq << 5);
        uint8_t fr[8];
        uint16_t pos = 0u;
        uint8_t counter = 0u;
        unsigned i;
        *sq = (uint8_t)((*sq + 1u) & 7u);
        if (n > FP_MAX_PAYLOAD) {
            return 0;
        }
        while (ok && (counter == 0u || pos < n)) {
            unsigned k = 0u;
            fr[k++] = (uint8_t)(s | counter);
            if (counter == 0u) {
                fr[k++] = (uint8_t)n;
            }
            for (i = k; i < 8u; ++i) {
                fr[i] = pos < n ? payload[pos++] : 0xFFu;
            }
            ok = send_frame(prio, pgn, address, dst, fr, 8u);
            counter++;
        }
    } else {
        if (n > 8u) {
            return 0;
        }
        ok = send_frame(prio, pgn, address, dst, payload, (uint8_t)n);
    }
    if (ok) {
        CNT(tx_messages);
    }
    return ok;
}

int ap_n2k_send_payload(uint32_t pgn, const uint8_t *payload, uint16_t len, uint8_t prio)
{
    ap_n2k_tick();
    if (state != ST_CLAIMED) {
        CNT(tx_blocked);
        return 0;
    }
    tx_pgn_add(pgn);
    return send_payload_raw(pgn, payload, len, AP_GLOBAL, prio);
}

int ap_n2k_request(uint32_t pgn)
{
    uint8_t p[3];
    p[0] = (uint8_t)(pgn & 0xFFu);
    p[1] = (uint8_t)((pgn >> 8) & 0xFFu);
    p[2] = (uint8_t)((pgn >> 16) & 0xFFu);
    return ap_n2k_send_payload(PGN_ISO_REQUEST, p, 3u, 6u);
}

static void send_claim_from(uint8_t src)
{
    uint8_t d[8];
    unsigned i;
    for (i = 0u; i < 8u; ++i) {
        d[i] = (uint8_t)((my_name >> (8u * i)) & 0xFFu);
    }
    (void)send_frame(6u, PGN_ADDRESS_CLAIM, src, AP_GLOBAL, d, 8u);
}

/* ---- the claim (AddressClaimer) ---- */

static void claim(void)
{
    t_claim = ap_now;
    state = ST_CLAIMING;
    fp_next.p = 0;
    CNT(claims_sent);
    send_claim_from(address);
}

void ap_n2k_init(uint64_t name, uint8_t preferred_address)
{
    my_name = name;
    preferred = preferred_address <= AP_MAX_ADDRESS ? preferred_address : AP_DEFAULT_ADDRESS;
    address = preferred;
    state = ST_IDLE;
    fp_next.p = 0;
    /* N2kNode._tx_pgns at start: the claim, the ISO acknowledgement, product information, the PGN list,
     * the heartbeat */
    n_tx_pgns = 0u;
    tx_pgn_add(PGN_ADDRESS_CLAIM);
    tx_pgn_add(PGN_ISO_ACK);
    tx_pgn_add(PGN_PRODUCT_INFO);
    tx_pgn_add(PGN_PGN_LIST);
    tx_pgn_add(PGN_HEARTBEAT);
}

void ap_n2k_start(void)
{
    started = 1u;
    address = preferred;
    claim();
}

static int free_address(uint8_t *out_addr)
{
    unsigned k;
    uint64_t dummy;
    if (!((my_name >> 63) & 1u)) {
        return 0;
    }
    for (k = 1u; k < AP_MAX_ADDRESS + 1u; ++k) {
        uint8_t a = (uint8_t)((address + k) % (AP_MAX_ADDRESS + 1u));
        if (!ap_name_at(a, &dummy)) {
            *out_addr = a;
            return 1;
        }
    }
    return 0;
}

static void on_claim(uint8_t src, uint64_t name)
{
    unsigned i;
    if (name == my_name) {
        return;
    }
    if (src == AP_NULL_ADDR || src > AP_MAX_ADDRESS) {
        for (i = 0u; i < AP_NAMES_MAX; ++i) {
            if (ap_names[i].used && ap_names[i].name == name) {
                ap_names[i].used = 0u;
            }
        }
        return;
    }
    for (i = 0u; i < AP_NAMES_MAX; ++i) {
        if (ap_names[i].used && ap_names[i].name == name && ap_names[i].addr != src) {
            ap_names[i].used = 0u;
        }
    }
    names_set(src, name);
    if (state == ST_IDLE || state == ST_CANNOT || src != address) {
        return;
    }
    if (my_name < name) {
        CNT(contentions_won);
        names_del_addr(src);
        if (state == ST_CLAIMING) {
            claim();
        } else {
            CNT(claims_sent);
            send_claim_from(address);
        }
        return;
    }
    CNT(contentions_lost);
    {
        uint8_t a;
        if (!free_address(&a)) {
            state = ST_CANNOT;
            address = AP_NULL_ADDR;
            fp_next.p = 0;
            CNT(claims_sent);
            send_claim_from(AP_NULL_ADDR);
            return;
        }
        address = a;
        CNT(address_changes);
        claim();
    }
}

/* ---- ISO requests ---- */

static void on_request(uint8_t src, uint8_t dst, uint32_t requested)
{
    if (requested == PGN_ADDRESS_CLAIM) {
        if (state != ST_IDLE) {
            CNT(claims_sent);
            send_claim_from(state != ST_CANNOT ? address : AP_NULL_ADDR);
        }
        CNT(requests_answered);
        return;
    }
    if (state != ST_CLAIMED) {
        return;
    }
    if (requested == PGN_PRODUCT_INFO) {
        (void)send_payload_raw(PGN_PRODUCT_INFO, product_info, AP_PRODUCT_INFO_LEN, AP_GLOBAL, 6u);
        CNT(requests_answered);
    } else if (requested == PGN_PGN_LIST) {
        uint8_t p[1u + 3u * TX_PGNS_MAX];
        unsigned i, n = 1u;
        p[0] = 0u;
        for (i = 0u; i < n_tx_pgns; ++i) {
            p[n++] = (uint8_t)(tx_pgns[i] & 0xFFu);
            p[n++] = (uint8_t)((tx_pgns[i] >> 8) & 0xFFu);
            p[n++] = (uint8_t)((tx_pgns[i] >> 16) & 0xFFu);
        }
        (void)send_payload_raw(PGN_PGN_LIST, p, (uint16_t)n, AP_GLOBAL, 6u);
        CNT(requests_answered);
    } else if (dst == address && src <= AP_MAX_ADDRESS) {
        uint8_t nak[8] = {1u, 255u, 0xFFu, 0xFFu, 0xFFu, 0u, 0u, 0u};
        nak[5] = (uint8_t)(requested & 0xFFu);
        nak[6] = (uint8_t)((requested >> 8) & 0xFFu);
        nak[7] = (uint8_t)((requested >> 16) & 0xFFu);
        (void)send_payload_raw(PGN_ISO_ACK, nak, 8u, src, 6u);
        CNT(naks_sent);
    }
}

/* ---- fast packet in (Reassembler) ---- */

static fp_partial_t *fp_find(uint8_t src, uint32_t pgn)
{
    unsigned i;
    for (i = 0u; i < FP_SLOTS; ++i) {
        if (fp[i].used && fp[i].src == src && fp[i].pgn == pgn) {
            return &fp[i];
        }
    }
    return 0;
}

static int mem_eq(const uint8_t *a, const uint8_t *b, unsigned n)
{
    unsigned i;
    for (i = 0u; i < n; ++i) {
        if (a[i] != b[i]) {
            return 0;
        }
    }
    return 1;
}

/* a chunk is compared over its stored bytes: the frame's bytes (up to 6 or 7) against what was kept */
static int chunk_eq(const fp_partial_t *p, unsigned counter, const uint8_t *d, unsigned n)
{
    unsigned off = counter == 0u ? 0u : 6u + 7u * (counter - 1u);
    unsigned want = counter == 0u ? 6u : 7u;
    return n == want && mem_eq(&p->data[off], d, n);
}

static void fp_drop(fp_partial_t *p, int reason)
{
    p->used = 0u;
    fp_next.p = 0; /* a slot is let go only here, on completion (fp_push) and at a clear */
    ap_app_counters[reason]++;
}

/* a and b the same instant (the same bits): the clock did not move, so a - b is 0 and no timeout can have
 * passed; an integer test instead of libgcc's soft double subtraction and comparison on every frame */
static int same_time(double a, double b)
{
    uint64_t x, y;
    memcpy(&x, &a, sizeof x);
    memcpy(&y, &b, sizeof y);
    return x == y;
}

static int timed_out(double t_last) { return !same_time(ap_now, t_last) && ap_now - t_last > FP_TIMEOUT; }

/* the whole payload (len bytes) when this frame completes a message, else 0; it points into the frame or
 * into the slot's buffer and stays valid until the next frame (no copy of up to 223 bytes) */
static const uint8_t *fp_push(uint8_t src, uint32_t pgn, const uint8_t *d, uint8_t n, uint16_t *len)
{
    uint8_t seq, counter;
    fp_partial_t *p;
    unsigned i;
    fp_next.p = 0;
    if (n < 1u) {
        CNT(fp_bad_length);
        return 0;
    }
    seq = (uint8_t)(d[0] >> 5);
    counter = (uint8_t)(d[0] & 0x1Fu);
    p = fp_find(src, pgn);
    if (p != 0 && timed_out(p->t_last)) {
        fp_drop(p, AP_CNT_fp_timeout);
        p = 0;
    }
    if (counter == 0u) {
        uint8_t length, nframes;
        if (p != 0) {
            /* Python: data[2:8] == chunks[0] (chunks[0] holds the frame-0 bytes after the length) */
            if (p->seq == seq && n >= 2u && d[1] == p->length && n - 2u == 6u && mem_eq(p->data, d + 2, 6u)) {
                CNT(fp_duplicate);
                p->t_last = ap_now;
                return 0;
            }
            fp_drop(p, AP_CNT_fp_restarted);
            p = 0;
        }
        if (n < 2u || d[1] > FP_MAX_PAYLOAD) {
            CNT(fp_bad_length);
            return 0;
        }
        length = d[1];
        nframes = (uint8_t)(length <= 6u ? 1u : 1u + (length - 6u + 6u) / 7u);
        if (nframes == 1u) {
            if ((unsigned)(n - 2u) < length) {
                CNT(fp_bad_length);
                return 0;
            }
            *len = length;
            CNT(fp_delivered);
            return d + 2;
        }
        if (n - 2u < 6u) {
            CNT(fp_bad_length);
            return 0;
        }
        for (i = 0u; i < FP_SLOTS; ++i) {
            if (!fp[i].used) {
                p = &fp[i];
                break;
            }
        }
        if (p == 0) { /* more messages in progress than slots: the oldest goes */
            unsigned oldest = 0u;
            for (i = 1u; i < FP_SLOTS; ++i) {
                if (fp[i].t_last < fp[oldest].t_last) {
                    oldest = i;
                }
            }
            p = &fp[oldest];
            CNT(fp_pool_full);
        }
        p->used = 1u;
        p->src = src;
        p->pgn = pgn;
        p->seq = seq;
        p->length = length;
        p->nframes = nframes;
        p->next_frame = 1u;
        p->t_last = ap_now;
        for (i = 0u; i < 6u; ++i) {
            p->data[i] = d[2u + i];
        }
        fp_next.p = p;
        fp_next.d0 = (uint8_t)(d[0] + 1u); /* counter 1 */
        return 0;
    }
    if (p == 0) {
        CNT(fp_orphan);
        return 0;
    }
    if (seq != p->seq) {
        fp_drop(p, AP_CNT_fp_out_of_order);
        CNT(fp_orphan);
        return 0;
    }
    if (counter < p->next_frame) {
        if (chunk_eq(p, counter, d + 1, (unsigned)(n - 1u))) {
            CNT(fp_duplicate);
            p->t_last = ap_now;
            return 0;
        }
        fp_drop(p, AP_CNT_fp_out_of_order);
        return 0;
    }
    if (counter > p->next_frame) {
        fp_drop(p, AP_CNT_fp_missing);
        return 0;
    }
    if (p->next_frame + 1u < p->nframes && n < 8u) {
        fp_drop(p, AP_CNT_fp_bad_length);
        return 0;
    }
    {
        unsigned off = 6u + 7u * (counter - 1u);
        unsigned k;
        /* the frames before the last are whole; the last may be short (the payload comes up short) */
        if (n == 8u) {
            memcpy(&p->data[off], d + 1, 7u);
        } else {
            for (k = 0u; k + 1u < n; ++k) {
                p->data[off + k] = d[1u + k];
            }
        }
        p->next_frame++;
        p->t_last = ap_now;
        if (p->next_frame < p->nframes) {
            /* a short last-but-not-last is refused above; remember a short chunk's size by its frame */
            fp_next.p = p;
            fp_next.d0 = (uint8_t)(d[0] + 1u); /* counter + 1 <= 31: within the counter's 5 bits */
            return 0;
        }
        p->used = 0u;
        if (off + (unsigned)(n - 1u) < p->length) {
            CNT(fp_bad_length);
            return 0;
        }
        *len = p->length;
        CNT(fp_delivered);
        return p->data;
    }
}

static void fp_expire(void)
{
    unsigned i;
    for (i = 0u; i < FP_SLOTS; ++i) {
        if (fp[i].used && timed_out(fp[i].t_last)) {
            fp_drop(&fp[i], AP_CNT_fp_timeout);
        }
    }
}

/* ---- timers (N2kNode._tick) ---- */

static void send_heartbeat(void)
{
    uint8_t p[8];
    ap_put_u16(p, 60000u);
    p[2] = hb_seq;
    p[3] = 0xC0u; /* controller 1 and 2 state 0, equipment status 0, reserved ones */
    p[4] = p[5] = p[6] = p[7] = 0xFFu;
    hb_seq = (uint8_t)((hb_seq + 1u) % 253u);
    if (send_payload_raw(PGN_HEARTBEAT, p, 8u, AP_GLOBAL, 7u)) {
        CNT(heartbeats_sent);
    }
}

void ap_n2k_tick(void)
{
    double now;
    if (!started) {
        return;
    }
    now = ap_now;
    if (ticked_valid && now == t_ticked && state != ST_CLAIMING) {
        return;
    }
    if (state == ST_CLAIMING && now - t_claim >= CLAIM_WAIT) {
        state = ST_CLAIMED;
        hb_valid = 1u;
        t_heartbeat = now;
    }
    if (state == ST_CLAIMED && hb_valid && now >= t_heartbeat) {
        send_heartbeat();
        t_heartbeat = t_heartbeat + HEARTBEAT_INTERVAL;
        if (t_heartbeat <= now) {
            t_heartbeat = now + HEARTBEAT_INTERVAL;
        }
    }
    fp_expire();
    ticked_valid = 1u;
    t_ticked = now;
}

/* ---- frames in (N2kNode.on_frame) ---- */

/* The next frame of the message the last fast-packet frame went on (a route's burst: up to 4 x 32 frames
 * of 129285): a whole frame with that frame's identifier, the next counter of the same sequence, not the
 * last, the clock where it was; 1 when taken here, with what the full path does to such a frame
 * (rx_frames counted, the 7 bytes kept, the next frame awaited; t_last already holds these bits of ap_now),
 * in about 35 instructions instead of 125. 0: ap_n2k_on_frame's full path decides. */
static int fp_next_frame(uint32_t id, const ap_can_frame_t *f)
{
    fp_partial_t *p = fp_next.p;
    unsigned d0 = f->data[0], nf = d0 & 0x1Fu;
    if (p == 0 || id != fp_next.id || f->len < 8u || d0 != fp_next.d0 || nf + 1u >= p->nframes ||
        !same_time(ap_now, p->t_last)) {
        return 0;
    }
    CNT(rx_frames);
    memcpy(&p->data[7u * nf - 1u], f->data + 1, 7u); /* 6 + 7 (nf - 1) */
    p->next_frame = (uint8_t)(nf + 1u);
    fp_next.d0 = (uint8_t)(d0 + 1u);
    return 1;
}

#if defined(__GNUC__)
#define FULL_PATH __attribute__((noinline)) /* its prologue (9 registers, the stack frame) not on the short path */
#else
#define FULL_PATH
#endif

static FULL_PATH int on_frame_full(const ap_can_frame_t *f, ap_msg_t *msg)
{
    uint32_t id = f->id & 0x1FFFFFFFu;
    uint8_t src = (uint8_t)(id & 0xFFu);
    uint8_t dst;
    uint32_t pgn;
    uint8_t n = f->len <= 8u ? f->len : 8u;
    const uint8_t *payload = f->data;
    uint16_t len = n;
    int plen, row;
    unsigned i;
    if (((id >> 16) & 0xFFu) < 240u) {
        pgn = (id >> 8) & 0x3FF00u;
        dst = (uint8_t)((id >> 8) & 0xFFu);
    } else {
        pgn = (id >> 8) & 0x3FFFFu;
        dst = AP_GLOBAL;
    }
    CNT(rx_frames);
    if (pgn == PGN_ADDRESS_CLAIM) {
        if (n >= 8u) {
            uint64_t name = 0u;
            for (i = 0u; i < 8u; ++i) {
                name |= (uint64_t)f->data[i] << (8u * i);
            }
            on_claim(src, name);
        } else {
            CNT(decode_errors);
        }
        return 0;
    }
    if (src == address && state != ST_IDLE) {
        CNT(own_frames);
        return 0;
    }
    if (dst != AP_GLOBAL && dst != address) {
        CNT(not_for_us);
        return 0;
    }
    row = pgn_row(pgn);
    if (is_fast_at(pgn, row)) {
        payload = fp_push(src, pgn, f->data, n, &len);
        if (payload == 0) {
            fp_next.id = id; /* fp_next.p: the slot it went on into, if any */
            return 0;
        }
    }
    if (pgn == PGN_ISO_REQUEST) {
        if (len >= 3u) {
            on_request(src, dst, (uint32_t)payload[0] | ((uint32_t)payload[1] << 8) | ((uint32_t)payload[2] << 16));
        } else {
            CNT(decode_errors);
        }
        return 0;
    }
    if (pgn == PGN_ISO_ACK) {
        CNT(acks_received);
        return 0;
    }
    plen = pgn_length_at(row);
    if (plen >= 0 && len < (uint16_t)plen) {
        CNT(decode_errors);
        return 0;
    }
    CNT(rx_messages);
    if (pgn == PGN_ROUTE) {
        ap_route_feed(payload, len); /* whole, in the order of arrival (the HAL's 129285) */
        return 0;
    }
    msg->pgn = pgn;
    msg->src = src;
    msg->len = (uint8_t)(len < AP_MSG_MAX ? len : AP_MSG_MAX);
    if (msg->len == 8u) { /* a single frame: one copy of 8 bytes, not a byte loop */
        memcpy(msg->data, payload, 8u);
    } else {
        for (i = 0u; i < msg->len; ++i) {
            msg->data[i] = payload[i];
        }
    }
    /* 129284: the next leg from the route as it is now (destination waypoint number at byte 20) */
    msg->bnx = pgn == PGN_NAV ? ap_route_next_leg(ap_get_u32(payload + 20)) : AP_ROUTE_NO_LEG;
    return 1;
}

int ap_n2k_on_frame(const ap_can_frame_t *f, ap_msg_t *msg)
{
    return fp_next_frame(f->id & 0x1FFFFFFFu, f) ? 0 : on_frame_full(f, msg);
}
