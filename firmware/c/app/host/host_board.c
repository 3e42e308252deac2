/* The host test board: ap_hal.h on plain memory, for the Python harness (firmware/c/app_harness.py) and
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
    memset(nv, 0xFF, sizeof nv);
}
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
        return 0;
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
void ap_hal_params(ap_app_params_t *p) { *p = host_params; }
