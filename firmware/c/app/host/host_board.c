/* The host test board: ap_hal.h on plain memory, for the Python harness (firmware/hal/c_node.py, firmware/c_firmware.py) and
 * the fuzzer. Frames go in through a queue the harness fills (host_push), frames sent are kept in a log
 * it reads (host_tx_*); the non-volatile store is a RAM array that can be told to tear a write (keep only
 * its first N bytes, as a power cut in the middle of a flash write); the clock and the parameters are set
 * by the harness. Not for a target. */
#include <string.h>

#include "ap_app.h"

#define RXQ 4096u
#define TXQ 8192u
#define NV_SIZE 256u

static ap_can_frame_t rxq[RXQ];
static unsigned rx_head, rx_n;
static ap_can_frame_t txq[TXQ];
static unsigned tx_n;
static unsigned tx_dropped;
static uint8_t nv[NV_SIZE];
static int nv_tear = -1; /* >= 0: the next write keeps only this many bytes, then fails */
static unsigned nv_writes;
static uint32_t millis;
static ap_app_params_t host_params;
static int timer_period = -1;
static ap_config_t host_config; /* the bank's configuration given by the harness (host_set_config) */
static double host_now;         /* the harness's clock, s (host_set_clock: lockstep on the board's clock) */
static double host_clock(void) { return host_now; }
/* the harness's own CAN driver (host_set_io): frames taken from its bus and put on it as the node asks */
typedef int (*host_rx_fn)(ap_can_frame_t *frame);
typedef int (*host_tx_fn)(const ap_can_frame_t *frame);
static host_rx_fn rx_fn;
static host_tx_fn tx_fn;
/* NMEA 0183 lines in (the second UART): a queue of lines the harness fills (host_push_line) */
#define LINEQ 256u
#define LINE_MAX 96u
static char lineq[LINEQ][LINE_MAX];
static unsigned line_len[LINEQ];
static unsigned line_head, line_n;

/* ---- the harness's side ---- */
void host_reset(void)
{
    rx_head = rx_n = tx_n = tx_dropped = 0u;
    line_head = line_n = 0u;
    nv_tear = -1;
    nv_writes = 0u;
    millis = 0u;
    timer_period = -1;
    memset(&host_params, 0, sizeof host_params);
    host_params.preferred_address = 20u;
    host_params.unique_number = 0x0A0001u;
    host_params.config = 0;
    host_params.clock_s = 0;
    host_now = 0.0;
    rx_fn = 0;
    tx_fn = 0;
    memset(&host_config, 0, sizeof host_config);
    memset(nv, 0xFF, sizeof nv);
}
/* The configuration the settings store is applied over at the next boot (ap_app_params_t.config): a blob
 * of sizeof(ap_config_t) bytes, the C record as built from a bank by firmware/design (firmware/c_firmware.py
 * packs it from the library's own descriptor of the record); n = 0: the generated table again. 0 on
 * success, -1 when the size is not the record's. */
int host_set_config(const uint8_t *blob, unsigned n)
{
    if (n == 0u) {
        host_params.config = 0;
        return 0;
    }
    if (n != (unsigned)sizeof host_config) {
        return -1;
    }
    memcpy(&host_config, blob, sizeof host_config);
    host_params.config = &host_config;
    return 0;
}
/* Lockstep on the harness's clock (ap_app_params_t.clock_s) from the next boot: on = 1; host_set_now sets it. */
void host_use_clock(int on) { host_params.clock_s = on ? host_clock : 0; }
void host_set_now(double t) { host_now = t; }
/* The harness as the CAN driver: ap_hal_can_receive asks rx (after the queue of host_push is empty: 1 and
 * the frame, or 0 when its bus has nothing), ap_hal_can_send hands each frame to tx at once (0 sent). So the
 * node's reads and writes reach the harness's bus in the order the node makes them, as the Python node's
 * do (a fault injector that draws a random number per frame sees the same sequence). 0, 0: the queue and
 * the log again. */
void host_set_io(host_rx_fn rx, host_tx_fn tx)
{
    rx_fn = rx;
    tx_fn = tx;
}
unsigned host_config_size(void) { return (unsigned)sizeof(ap_config_t); }
const ap_config_t *host_config_in_use(void) { return ap_app_config(); }
void host_set_params(uint8_t lockstep, uint8_t address, uint32_t unique, uint8_t any, uint8_t n_names,
                     const uint64_t *names, uint8_t n_addrs, const uint8_t *addrs)
{
    unsigned i;
    host_params.lockstep = lockstep;
    host_params.preferred_address = address;
    host_params.unique_number = unique;
    host_params.accept_any = any;
    host_params.n_accept_names = n_names;
    host_params.n_accept_addrs = n_addrs;
    for (i = 0u; i < AP_ACCEPT_MAX; ++i) {
        host_params.accept_names[i] = i < n_names ? names[i] : 0u;
        host_params.accept_addrs[i] = i < n_addrs ? addrs[i] : 0u;
    }
}
void host_set_n0183(uint8_t on) { host_params.n0183_sensors = on; }
/* one NMEA 0183 line (as the UART gives it: up to LINE_MAX bytes kept); -1 when the queue is full */
int host_push_line(const char *s, unsigned n)
{
    unsigned k = (line_head + line_n) % LINEQ;
    if (line_n >= LINEQ) {
        return -1;
    }
    if (n > LINE_MAX) {
        n = LINE_MAX;
    }
    memcpy(lineq[k], s, n);
    line_len[k] = n;
    line_n++;
    return 0;
}
int host_push(uint32_t id, uint8_t len, const uint8_t *data)
{
    ap_can_frame_t *f;
    unsigned i;
    if (rx_n >= RXQ) {
        return -1;
    }
    f = &rxq[(rx_head + rx_n) % RXQ];
    f->id = id;
    f->len = len > 8u ? 8u : len;
    for (i = 0u; i < 8u; ++i) {
        f->data[i] = i < f->len ? data[i] : 0u;
    }
    rx_n++;
    return 0;
}
/* Frames packed back to back as a Zenoh CAN sample carries them (bus/transports/zenoh_bus.py: per frame a
 * big-endian SocketCAN can_id with bit 31 = extended, the data length, a flags byte, the data): a whole
 * sample queued in one call. Only extended data frames without flags are the node's (NMEA 2000); any
 * other well-formed frame is skipped and counted in *skipped. Returns the frames queued, or -1 when the
 * buffer does not parse (the frames before the bad part are queued) or -2 when the queue is full. */
int host_push_packed(const uint8_t *buf, unsigned n, unsigned *skipped)
{
    unsigned off = 0u;
    int queued = 0;
    while (off < n) {
        uint32_t id;
        unsigned len;
        uint8_t flags;
        if (n - off < 6u) {
            return -1;
        }
        id = ((uint32_t)buf[off] << 24) | ((uint32_t)buf[off + 1u] << 16) | ((uint32_t)buf[off + 2u] << 8) |
             (uint32_t)buf[off + 3u];
        len = buf[off + 4u];
        flags = buf[off + 5u];
        if ((id & 0x40000000u) != 0u && (flags & 0x01u) == 0u) {
            len = 0u; /* a remote frame carries only its DLC */
        }
        if (off + 6u + len > n || len > 64u) {
            return -1;
        }
        if ((id & 0xE0000000u) == 0x80000000u && flags == 0u && len <= 8u) {
            if (host_push(id & 0x1FFFFFFFu, (uint8_t)len, buf + off + 6u) != 0) {
                return -2;
            }
            queued++;
        } else if (skipped != 0) {
            (*skipped)++;
        }
        off += 6u + len;
    }
    return queued;
}
/* The frames sent since the last take, packed as host_push_packed reads them, into buf (cap bytes; 14 a
 * frame at most); the log is cleared. Returns the bytes written (frames that do not fit stay in the log:
 * call again). */
unsigned host_take_packed(uint8_t *buf, unsigned cap, unsigned *frames)
{
    unsigned i = 0u, off = 0u, k;
    while (i < tx_n && off + 6u + txq[i].len <= cap) {
        uint32_t id = (txq[i].id & 0x1FFFFFFFu) | 0x80000000u;
        buf[off] = (uint8_t)(id >> 24);
        buf[off + 1u] = (uint8_t)(id >> 16);
        buf[off + 2u] = (uint8_t)(id >> 8);
        buf[off + 3u] = (uint8_t)id;
        buf[off + 4u] = txq[i].len;
        buf[off + 5u] = 0u;
        memcpy(buf + off + 6u, txq[i].data, txq[i].len);
        off += 6u + txq[i].len;
        i++;
    }
    if (frames != 0) {
        *frames = i;
    }
    for (k = i; k < tx_n; ++k) {
        txq[k - i] = txq[k];
    }
    tx_n -= i;
    return off;
}
unsigned host_tx_count(void) { return tx_n; }
const ap_can_frame_t *host_tx_frame(unsigned i) { return i < tx_n ? &txq[i] : 0; }
void host_tx_clear(void) { tx_n = 0u; }
unsigned host_rx_pending(void) { return rx_n; }
void host_set_millis(uint32_t ms) { millis = ms; }
int host_timer_period(void) { return timer_period; }
uint8_t *host_nv(void) { return nv; }
unsigned host_nv_writes(void) { return nv_writes; }
void host_nv_tear(int keep) { nv_tear = keep; }
unsigned host_counter_count(void) { return AP_CNT_COUNT; }
uint32_t host_counter(unsigned i) { return i < AP_CNT_COUNT ? ap_app_counters[i] : 0u; }
const char *host_counter_name(unsigned i) { return ap_app_counter_name((int)i); }
const ap_outputs_t *host_outputs(void) { return ap_app_outputs(); }
uint8_t host_address(void) { return ap_app_address(); }

/* ---- the HAL ---- */
int ap_hal_can_init(void) { return 0; }
int ap_hal_can_send(const ap_can_frame_t *frame)
{
    if (tx_fn != 0) {
        return tx_fn(frame);
    }
    if (tx_n >= TXQ) {
        tx_dropped++;
        return -1;
    }
    txq[tx_n++] = *frame;
    return 0;
}
int ap_hal_can_receive(ap_can_frame_t *frame)
{
    if (rx_n == 0u) {
        return rx_fn != 0 ? (rx_fn(frame) > 0 ? 1 : 0) : 0;
    }
    *frame = rxq[rx_head];
    rx_head = (rx_head + 1u) % RXQ;
    rx_n--;
    return 1;
}
unsigned ap_hal_n0183_read(char *buf, unsigned max)
{
    unsigned n;
    if (line_n == 0u) {
        return 0u;
    }
    n = line_len[line_head] < max ? line_len[line_head] : max;
    memcpy(buf, lineq[line_head], n);
    line_head = (line_head + 1u) % LINEQ;
    line_n--;
    return n;
}
int ap_hal_timer_start(uint16_t period_ms)
{
    timer_period = period_ms;
    return 0;
}
uint8_t ap_hal_timer_overrun(void) { return 0u; }
uint16_t ap_hal_nv_size(void) { return NV_SIZE; }
int ap_hal_nv_read(uint16_t offset, uint8_t *buf, uint16_t n)
{
    if ((unsigned)offset + n > NV_SIZE) {
        return -1;
    }
    memcpy(buf, nv + offset, n);
    return 0;
}
int ap_hal_nv_write(uint16_t offset, const uint8_t *buf, uint16_t n)
{
    if ((unsigned)offset + n > NV_SIZE) {
        return -1;
    }
    nv_writes++;
    if (nv_tear >= 0) {
        unsigned keep = (unsigned)nv_tear < n ? (unsigned)nv_tear : n;
        memcpy(nv + offset, buf, keep);
        nv_tear = -1;
        return -1;
    }
    memcpy(nv + offset, buf, n);
    return 0;
}
uint32_t ap_hal_millis(void) { return millis; }
void ap_hal_idle(void) {} /* nothing to wait for: the harness moves the clock */
void ap_hal_params(ap_app_params_t *p) { *p = host_params; }
