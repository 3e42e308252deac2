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

static int hexval(uint8_t c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

/* n hex digits at p -> *out; 0 on success */
static int hexnum(const uint8_t *p, uint32_t n, uint32_t *out)
{
    uint32_t v = 0u, i;
    for (i = 0u; i < n; ++i) {
        int d = hexval(p[i]);
        if (d < 0) {
            return -1;
        }
        v = (v << 4) | (uint32_t)d;
    }
    *out = v;
    return 0;
}

/* A data frame line: T (idlen 8) or t (idlen 3). 0 ok (frame filled), -1 malformed. */
static int parse_frame(uint32_t idlen, ap_can_frame_t *f)
{
    uint32_t id, dlc, i, v;
    if (line_len < 1u + idlen + 1u) {
        return -1;
    }
    if (hexnum(&line[1], idlen, &id) != 0 || hexnum(&line[1u + idlen], 1u, &dlc) != 0 || dlc > 8u) {
        return -1;
    }
    if (line_len != 1u + idlen + 1u + 2u * dlc) {
        return -1;
    }
    if (idlen == 8u ? id > 0x1FFFFFFFu : id > 0x7FFu) {
        return -1;
    }
    f->id = id;
    f->len = (uint8_t)dlc;
    for (i = 0u; i < dlc; ++i) {
        if (hexnum(&line[2u + idlen + 2u * i], 2u, &v) != 0) {
            return -1;
        }
        f->data[i] = (uint8_t)v;
    }
    for (; i < 8u; ++i) {
        f->data[i] = 0u;
    }
    return 0;
}

static void command(void)
{
    ap_can_frame_t f;
    uint8_t c = line[0];
    switch (c) {
    case 'T':
        if (st.open != 1u || parse_frame(8u, &f) != 0) {
            bel();
            return;
        }
        if (rxq_head - rxq_tail >= SLCAN_RXQ) {
            st.rx_dropped++;
            st.flags |= 0x01u;
            bel();
            return;
        }
        rxq[rxq_head & (SLCAN_RXQ - 1u)] = f;
        rxq_head = rxq_head + 1u;
        st.rx_frames++;
        reply("Z\r", 2u);
        return;
    case 't':
    case 'r':
    case 'R':
        if (st.open != 1u || (c == 't' && parse_frame(3u, &f) != 0)) {
            bel();
            return;
        }
        st.not_extended++;
        reply(c == 'R' ? "Z\r" : "z\r", 2u);
        return;
    case 'S':
        if (line_len == 2u && line[1] == '5' && st.open == 0u) {
            ok();
        } else {
            bel();
        }
        return;
    case 'O':
    case 'L':
        if (line_len == 1u && st.open == 0u) {
            st.open = c == 'O' ? 1u : 2u;
            ok();
        } else {
            bel();
        }
        return;
    case 'C':
        if (line_len == 1u && st.open != 0u) {
            st.open = 0u;
            ok();
            slcan_on_close();
        } else {
            bel();
        }
        return;
    case 'V':
        if (line_len == 1u) {
            reply("V1016\r", 6u);
        } else {
            bel();
        }
        return;
    case 'N':
        if (line_len == 1u) {
            reply("NA386\r", 6u);
        } else {
            bel();
        }
        return;
    case 'F':
        if (line_len == 1u) {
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
        return;
    case 'Z':
        if (line_len == 2u && line[1] == '0') {
            ok();
        } else {
            bel();
        }
        return;
    case 'M':
    case 'm':
        if (line_len == 9u) {
            ok();
        } else {
            bel();
        }
        return;
    default:
        bel();
        return;
    }
}

int slcan_rx_byte(uint8_t b)
{
    if (b == '\n') {
        return 0;
    }
    if (b == '\r') {
        if (line_overflow != 0u) {
            bel();
        } else if (line_len > 0u) {
            command();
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
    put('T');
    for (i = 0u; i < 8u; ++i) {
        put((uint8_t)hexdig[(id >> (28u - 4u * i)) & 0xFu]);
    }
    put((uint8_t)('0' + n));
    for (i = 0u; i < n; ++i) {
        put((uint8_t)hexdig[frame->data[i] >> 4]);
        put((uint8_t)hexdig[frame->data[i] & 0xFu]);
    }
    put('\r');
    st.tx_frames++;
    return 0;
}
