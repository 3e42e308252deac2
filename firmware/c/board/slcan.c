/* SLCAN (Lawicel) device side: see slcan.h. Portable C99, no hardware access. */
#include "slcan.h"

#include <stddef.h>

static uint8_t line[SLCAN_LINE_MAX];
static uint32_t line_len;
static uint8_t line_overflow;

static ap_can_frame_t rxq[SLCAN_RXQ];
static uint32_t rxq_head, rxq_tail; /* head: written by the line parser, tail: by the node */

static uint8_t txb[SLCAN_TXB];
static uint32_t txb_head, txb_tail;

static slcan_stats_t st;

static const char hexdig[16] = {'0', '1', '2', '3', '4', '5', '6', '7',
                                '8', '9', 'A', 'B', 'C', 'D', 'E', 'F'};

void slcan_init(void)
{
    line_len = 0u;
    line_overflow = 0u;
    rxq_head = rxq_tail = 0u;
    txb_head = txb_tail = 0u;
    st = (slcan_stats_t){0};
}

const slcan_stats_t *slcan_stats(void) { return &st; }

void slcan_note_overrun(void) { st.flags |= 0x08u; }

static uint32_t tx_free(void) { return SLCAN_TXB - (txb_head - txb_tail); }

uint32_t slcan_tx_pending(void) { return txb_head - txb_tail; }

uint8_t slcan_tx_take(void)
{
    uint8_t b = txb[txb_tail & (SLCAN_TXB - 1u)];
    txb_tail = txb_tail + 1u;
    return b;
}

uint32_t slcan_tx_chunk(const uint8_t **p)
{
    uint32_t at = txb_tail & (SLCAN_TXB - 1u), n = txb_head - txb_tail;
    *p = &txb[at];
    return n < SLCAN_TXB - at ? n : SLCAN_TXB - at;
}

void slcan_tx_consume(uint32_t n) { txb_tail += n; }

static void put(uint8_t b)
{
    txb[txb_head & (SLCAN_TXB - 1u)] = b;
    txb_head = txb_head + 1u;
}

/* A reply: dropped whole when it does not fit (the host times out as on a lost reply). */
static void reply(const char *s, uint32_t n)
{
    uint32_t i;
    if (tx_free() < n) {
        return;
    }
    for (i = 0u; i < n; ++i) {
        put((uint8_t)s[i]);
    }
}

static void ok(void) { reply("\r", 1u); }

static void bel(void)
{
    st.bad_lines++;
    reply("\a", 1u);
}

/* The value of each character as a hex digit, 0x10 for anything else: one compare and one load a digit,
 * and one test of the OR of a field's digits (table-driven: no branch per character). The table covers
 * '0'..'f' only (55 bytes instead of 256: the PIL image's flash, pilburst). */
#define H_ 0x10u
#define H_ROW H_, H_, H_, H_, H_, H_, H_, H_, H_, H_, H_, H_, H_, H_, H_, H_
static const uint8_t hexv_t[55] = {
    0u, 1u, 2u, 3u, 4u, 5u, 6u, 7u, 8u, 9u, H_, H_, H_, H_, H_, H_,           /* 0x30 '0'..'9' */
    H_, 10u, 11u, 12u, 13u, 14u, 15u, H_, H_, H_, H_, H_, H_, H_, H_, H_,     /* 0x40 'A'..'F' */
    H_ROW,                                                                    /* 0x50 */
    H_, 10u, 11u, 12u, 13u, 14u, 15u};                                        /* 0x60 'a'..'f' */
#undef H_ROW
static inline uint32_t hexv_of(uint8_t c)
{
    uint32_t k = (uint32_t)c - 0x30u;
    return k < sizeof hexv_t ? hexv_t[k] : H_;
}
#define hexv_at(c) hexv_of(c)

/* A data frame line p[0..n-1]: T (idlen 8) or t (idlen 3). 0 ok (frame filled), -1 malformed. */
static int parse_frame(const uint8_t *p, uint32_t n, uint32_t idlen, ap_can_frame_t *f)
{
    uint32_t id = 0u, dlc, i, bad;
    const uint8_t *d;
    if (n < 1u + idlen + 1u) {
        return -1;
    }
    bad = 0u;
    for (i = 1u; i <= idlen; ++i) {
        uint32_t v = hexv_at(p[i]);
        bad |= v;
        id = (id << 4) | v;
    }
    dlc = hexv_at(p[1u + idlen]);
    if ((bad & H_) != 0u || dlc > 8u || n != 2u + idlen + 2u * dlc) {
        return -1;
    }
    if (idlen == 8u ? id > 0x1FFFFFFFu : id > 0x7FFu) {
        return -1;
    }
    d = &p[2u + idlen];
    for (i = 0u; i < dlc; ++i) {
        uint32_t hi = hexv_at(d[2u * i]), lo = hexv_at(d[2u * i + 1u]);
        bad |= hi | lo;
        f->data[i] = (uint8_t)((hi << 4) | lo);
    }
    if ((bad & H_) != 0u) {
        return -1;
    }
    for (; i < 8u; ++i) {
        f->data[i] = 0u;
    }
    f->id = id;
    f->len = (uint8_t)dlc;
    return 0;
}
#undef H_

/* One command line p[0..n-1] (n > SLCAN_LINE_MAX: a line too long). Returns 1 for a well-formed T frame
 * while open (in *f, not yet answered: the caller queues or refuses it), 0 when the line was answered. */
static int command(const uint8_t *p, uint32_t n, ap_can_frame_t *f)
{
    uint8_t c = p[0];
    if (n > SLCAN_LINE_MAX) {
        bel();
        return 0;
    }
    switch (c) {
    case 'T':
        if (st.open != 1u || parse_frame(p, n, 8u, f) != 0) {
            bel();
            return 0;
        }
        return 1;
    case 't':
    case 'r':
    case 'R':
        if (st.open != 1u || (c == 't' && parse_frame(p, n, 3u, f) != 0)) {
            bel();
            return 0;
        }
        st.not_extended++;
        reply(c == 'R' ? "Z\r" : "z\r", 2u);
        return 0;
    case 'S':
        if (n == 2u && p[1] == '5' && st.open == 0u) {
            ok();
        } else {
            bel();
        }
        return 0;
    case 'O':
    case 'L':
        if (n == 1u && st.open == 0u) {
            st.open = c == 'O' ? 1u : 2u;
            ok();
        } else {
            bel();
        }
        return 0;
    case 'C':
        if (n == 1u && st.open != 0u) {
            st.open = 0u;
            ok();
            slcan_on_close();
        } else {
            bel();
        }
        return 0;
    case 'V':
        if (n == 1u) {
            reply("V1016\r", 6u);
        } else {
            bel();
        }
        return 0;
    case 'N':
        if (n == 1u) {
            reply("NA386\r", 6u);
        } else {
            bel();
        }
        return 0;
    case 'F':
        if (n == 1u) {
            char r[4];
            r[0] = 'F';
            r[1] = hexdig[(st.flags >> 4) & 0xFu];
            r[2] = hexdig[st.flags & 0xFu];
            r[3] = '\r';
            reply(r, 4u);
            st.flags = 0u;
        } else {
            bel();
        }
        return 0;
    case 'Z':
        if (n == 2u && p[1] == '0') {
            ok();
        } else {
            bel();
        }
        return 0;
    case 'M':
    case 'm':
        if (n == 9u) {
            ok();
        } else {
            bel();
        }
        return 0;
    default:
        bel();
        return 0;
    }
}

int slcan_line(const uint8_t *p, uint32_t n, ap_can_frame_t *frame)
{
    if (n == 0u || command(p, n, frame) == 0) {
        return 0;
    }
    st.rx_frames++;
    reply("Z\r", 2u);
    return 1;
}

int slcan_rx_byte(uint8_t b)
{
    if (b == '\n') {
        return 0;
    }
    if (b == '\r') {
        ap_can_frame_t f;
        if (line_overflow != 0u) {
            bel();
        } else if (line_len > 0u && command(line, line_len, &f) != 0) {
            if (rxq_head - rxq_tail >= SLCAN_RXQ) {
                st.rx_dropped++;
                st.flags |= 0x01u;
                bel();
            } else {
                rxq[rxq_head & (SLCAN_RXQ - 1u)] = f;
                rxq_head = rxq_head + 1u;
                st.rx_frames++;
                reply("Z\r", 2u);
            }
        }
        line_len = 0u;
        line_overflow = 0u;
        return 1;
    }
    if (line_len < SLCAN_LINE_MAX) {
        line[line_len++] = b;
    } else {
        line_overflow = 1u;
    }
    return 0;
}

int slcan_rx_room(void) { return rxq_head - rxq_tail < SLCAN_RXQ; }

int slcan_can_receive(ap_can_frame_t *frame)
{
    if (rxq_head == rxq_tail) {
        return 0;
    }
    *frame = rxq[rxq_tail & (SLCAN_RXQ - 1u)];
    rxq_tail = rxq_tail + 1u;
    return 1;
}

int slcan_can_send(const ap_can_frame_t *frame)
{
    uint32_t i, id = frame->id;
    uint32_t n = frame->len;
    if (st.open == 0u || n > 8u || id > 0x1FFFFFFFu || tx_free() < 11u + 2u * n) {
        st.tx_dropped++;
        if (st.open != 0u) {
            st.flags |= 0x02u;
        }
        return -1;
    }
    {
        /* encoded straight into the ring, a table lookup a digit (the ring's size is a power of two) */
        uint32_t h = txb_head;
        const uint8_t *d = frame->data;
#define PUT(b) (txb[(h++) & (SLCAN_TXB - 1u)] = (uint8_t)(b))
        PUT('T');
        PUT(hexdig[(id >> 28) & 0xFu]);
        PUT(hexdig[(id >> 24) & 0xFu]);
        PUT(hexdig[(id >> 20) & 0xFu]);
        PUT(hexdig[(id >> 16) & 0xFu]);
        PUT(hexdig[(id >> 12) & 0xFu]);
        PUT(hexdig[(id >> 8) & 0xFu]);
        PUT(hexdig[(id >> 4) & 0xFu]);
        PUT(hexdig[id & 0xFu]);
        PUT('0' + n);
        for (i = 0u; i < n; ++i) {
            PUT(hexdig[d[i] >> 4]);
            PUT(hexdig[d[i] & 0xFu]);
        }
        PUT('\r');
#undef PUT
        txb_head = h;
    }
    st.tx_frames++;
    return 0;
}
