/* Board support for QEMU's mps2-an386 (ARM MPS2 with the AN386 image: a Cortex-M4 at 25 MHz).
 *
 * The one file of this board: the vector table and reset, the CMSDK UART0 driver (receive interrupt into
 * a byte ring, transmit polled from the SLCAN module's buffer), the SLCAN line on it as the CAN bus
 * (board/slcan.c: the image speaks Lawicel to the host exactly as a USB-CAN adapter does), SysTick as
 * the task timer with overrun detection, the non-volatile storage as a host file through semihosting
 * (the byte image of firmware/settings.py FileEeprom: 128 bytes, erased 0xFF; torn writes simulated by
 * option), the command line (semihosting), and main(). No C library: semihosting calls are made
 * directly (bkpt 0xAB).
 *
 * Command line (QEMU -append): --nv PATH (the settings image; without it the storage is RAM only and
 * erased at each start), --nv-tear K (the K-th write stores half of its bytes and the board loses power:
 * QEMU exits with status 3), and whatever the application reads through ap_board_option(). */
#include <stddef.h>
#include <stdint.h>

#include "ap_app.h"
#include "ap_board.h"
#include "ap_hal.h"
#include "slcan.h"

/* ---- registers ---- */
#define REG(a) (*(volatile uint32_t *)(a))
#define UART0_BASE 0x40004000u
#define UART_DATA REG(UART0_BASE + 0x00u)
#define UART_STATE REG(UART0_BASE + 0x04u) /* bit0 TX full, bit1 RX full, bit2 TX overrun, bit3 RX overrun */
#define UART_CTRL REG(UART0_BASE + 0x08u)  /* bit0 TX en, bit1 RX en, bit3 RX interrupt en */
#define UART_INTSTATUS REG(UART0_BASE + 0x0Cu)
#define UART_BAUDDIV REG(UART0_BASE + 0x10u)
#define UART0_RX_IRQ 0u
#define NVIC_ISER0 REG(0xE000E100u)

#define CPU_HZ 25000000u
#define COUNTS_PER_MS (CPU_HZ / 1000u)

/* ---- semihosting ---- */
#define SYS_OPEN 0x01
#define SYS_CLOSE 0x02
#define SYS_WRITE0 0x04
#define SYS_WRITE 0x05
#define SYS_READ 0x06
#define SYS_SEEK 0x0A
#define SYS_FLEN 0x0C
#define SYS_GET_CMDLINE 0x15
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void sh_exit(uint32_t status)
{
    uint32_t blk[2] = {ADP_STOPPED_APPLICATION_EXIT, status};
    (void)semihost(SYS_EXIT_EXTENDED, blk);
    for (;;) {
    }
}

void ap_board_log(const char *text) { (void)semihost(SYS_WRITE0, text); }

/* ---- the command line ---- */
/* The command line is read at boot only (the options, the settings file): with the NMEA 0183 port its
 * 256 bytes then hold the port's line slots (n0183_rx, below: 352 bytes, the union's size), started after
 * ap_app_boot */
#define N1_SLOTS 4u  /* lines received and not yet read (a power of two: no division a byte) */
#define N1_LEN 84u   /* a slot: up to 83 characters before the LF (an NMEA 0183 line: at most 82 with CR LF) */
typedef struct {
    volatile uint32_t head; /* lines completed (the interrupt) */
    volatile uint32_t tail; /* lines read (ap_hal_n0183_read) */
    uint32_t fill;          /* characters of the line being received */
    uint8_t n[N1_SLOTS];    /* each complete line's length (N1_LEN with its last byte not CR: too long) */
    char buf[N1_SLOTS][N1_LEN];
} n0183_rx_t;
static union {
    char cmdline[256];
    n0183_rx_t n1;
} boot_ram;
#define cmdline (boot_ram.cmdline)
static uint32_t cmdline_len;

static void cmdline_read(void)
{
    uint32_t blk[2];
    blk[0] = (uint32_t)(uintptr_t)cmdline;
    blk[1] = sizeof cmdline - 1u;
    if (semihost(SYS_GET_CMDLINE, blk) != 0) {
        cmdline_len = 0u;
        cmdline[0] = '\0';
        return;
    }
    cmdline_len = blk[1] < sizeof cmdline - 1u ? blk[1] : (uint32_t)sizeof cmdline - 1u;
    cmdline[cmdline_len] = '\0';
    /* split into NUL-terminated words in place */
    for (uint32_t i = 0u; i < cmdline_len; ++i) {
        if (cmdline[i] == ' ') {
            cmdline[i] = '\0';
        }
    }
}

static int word_is(const char *w, const char *name)
{
    /* w == "--" name */
    if (w[0] != '-' || w[1] != '-') {
        return 0;
    }
    w += 2;
    while (*name != '\0' && *w == *name) {
        ++w;
        ++name;
    }
    return *w == '\0' && *name == '\0';
}

const char *ap_board_option(const char *name)
{
    uint32_t i = 0u;
    while (i < cmdline_len) {
        const char *w = &cmdline[i];
        uint32_t n = 0u;
        while (w[n] != '\0') {
            ++n;
        }
        if (n > 0u && word_is(w, name)) {
            uint32_t j = i + n + 1u;
            while (j < cmdline_len && cmdline[j] == '\0') {
                ++j;
            }
            return j < cmdline_len ? &cmdline[j] : 0;
        }
        i += n + 1u;
    }
    return 0;
}

static uint64_t parse_u64(const char *s)
{
    uint64_t v = 0u;
    if (s != 0 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
        for (s += 2; *s != '\0'; ++s) {
            int d = (*s >= '0' && *s <= '9') ? *s - '0'
                    : (*s >= 'a' && *s <= 'f') ? *s - 'a' + 10
                    : (*s >= 'A' && *s <= 'F') ? *s - 'A' + 10 : -1;
            if (d < 0) {
                break;
            }
            v = (v << 4) | (uint64_t)d;
        }
        return v;
    }
    while (s != 0 && *s >= '0' && *s <= '9') {
        v = v * 10u + (uint64_t)(*s - '0');
        ++s;
    }
    return v;
}

static int starts(const char *s, const char *prefix)
{
    while (*prefix != '\0') {
        if (*s++ != *prefix++) {
            return 0;
        }
    }
    return 1;
}

/* the application's parameters from the command line (the options of `autopilot run`) */
void ap_hal_params(ap_app_params_t *p)
{
    const char *v = ap_board_option("clock");
    uint32_t i = 0u;
    if (v != 0) {
        p->lockstep = starts(v, "lockstep") ? 1u : 0u;
    }
    if ((v = ap_board_option("address")) != 0 && parse_u64(v) <= 251u) {
        p->preferred_address = (uint8_t)parse_u64(v);
    }
    if ((v = ap_board_option("unique")) != 0 && parse_u64(v) <= 0x1FFFFFu) {
        p->unique_number = (uint32_t)parse_u64(v);
    }
#if AP_N0183
    /* --n0183 on: heading, rate of turn and speed from NMEA 0183 on UART1; --marker on: lockstep waits for
     * each tick's $PSSTK (autopilot pil --nmea) */
    if ((v = ap_board_option("n0183")) != 0 && starts(v, "on")) {
        p->n0183_sensors = 1u;
    }
    if ((v = ap_board_option("marker")) != 0 && starts(v, "on")) {
        p->wait_marker = 1u;
        p->marker_timeout_ms = 5000u; /* QEMU's two sockets may drift apart by a second under load */
    }
#endif
    /* every --accept-from */
    while (i < cmdline_len) {
        const char *w = &cmdline[i];
        uint32_t n = 0u;
        while (w[n] != '\0') {
            ++n;
        }
        if (n > 0u && word_is(w, "accept-from") && i + n + 1u < cmdline_len) {
            const char *a = &cmdline[i + n + 1u];
            if (starts(a, "any")) {
                p->accept_any = 1u;
            } else if (starts(a, "name:") && p->n_accept_names < AP_ACCEPT_MAX) {
                p->accept_names[p->n_accept_names++] = parse_u64(a + 5);
            } else if (starts(a, "addr:") && p->n_accept_addrs < AP_ACCEPT_MAX && parse_u64(a + 5) <= 251u) {
                p->accept_addrs[p->n_accept_addrs++] = (uint8_t)parse_u64(a + 5);
            }
        }
        i += n + 1u;
    }
}

/* ---- time: SysTick, from reset: free-running with a 500 ms period, then the task period ---- */
#define SYSTICK_FREE_RUN_MS 500u
#define SYSTICK_CSR_ON 7u /* processor clock, interrupt, enable */
#include "cortexm_systick.h"

/* ---- sleep: asleep while the line slots (head, tail) hold no line, SysTick has not wrapped since `wraps`
 * and nothing waits to be sent; checked with the interrupts masked, so that one arriving between the check
 * and wfi still wakes it; the handler runs at cpsie and the loop checks again (a wake-up for a byte that
 * ends no line costs this loop and the handler only). The time asleep is counted as idle (the board's busy
 * figure is the time since boot minus it, interrupt handlers included). At most one SysTick wrap falls in a
 * sleep (the wrap itself wakes it): the down-counter read higher after the sleep than before it has
 * reloaded once. The main loop sleeps on UART0's slots, the node's marker wait (ap_hal_idle) on UART1's. */
static uint64_t idle_counts;
static void sleep_while_idle(const volatile uint32_t *head, const volatile uint32_t *tail, uint32_t wraps)
{
    __asm__ volatile("cpsid i" ::: "memory");
    while (*head == *tail && systick_wraps == wraps && slcan_tx_pending() == 0u) {
        uint32_t s0 = SYST_CVR, s1;
#ifndef AP_NO_WFI
        __asm__ volatile("wfi" ::: "memory");
#endif
        s1 = SYST_CVR;
        idle_counts += s1 > s0 ? s0 + (systick_reload + 1u) - s1 : s0 - s1;
        __asm__ volatile("cpsie i" ::: "memory");
        __asm__ volatile("cpsid i" ::: "memory");
    }
    __asm__ volatile("cpsie i" ::: "memory");
}

/* ---- UART0: the receive interrupt cuts the bytes into line slots; transmit from the SLCAN buffer ----
 *
 * The interrupt does the only per-byte work of the receive side: a byte into the slot of the line being
 * received, a CR completes the slot (its length stored, the head advanced). The main loop is woken for
 * nothing else (a wake-up that finds no complete line goes back to sleep at once) and parses each complete
 * line once, in place (slcan_line). When every slot is full the interrupt leaves the byte in the UART's
 * data register: QEMU then takes no more from the socket (the host's TCP send waits), and the main loop
 * pends the interrupt again once it has freed a slot; nothing is dropped. */
#define RXL 8u      /* line slots (a power of two) */
#define RXL_LEN 32u /* a slot: SLCAN_LINE_MAX characters */
#define NVIC_ISPR0 REG(0xE000E200u)
/* one record, one base address for the interrupt */
static struct {
    volatile uint32_t head;   /* lines completed (the interrupt) */
    volatile uint32_t tail;   /* lines taken (the main loop) */
    uint32_t fill;            /* characters of the line being received (the interrupt) */
    volatile uint32_t stalled; /* the interrupt left a byte in the data register (every slot full) */
    uint8_t n[RXL];           /* each complete line's length (RXL_LEN + 1: it was too long) */
    uint8_t buf[RXL][RXL_LEN];
} rx;
static uint32_t uart_overruns;

void uart0_rx_handler(void);
void uart0_rx_handler(void)
{
    /* clear first, then drain: a byte that lands after the last read raises the interrupt again (cleared
     * after the drain it would sit in the data register with no interrupt to fetch it) */
    uint32_t head = rx.head, n = rx.fill;
    UART_INTSTATUS = 2u;
    while ((UART_STATE & 2u) != 0u) {
        uint32_t b;
        if (head - rx.tail >= RXL) {
            rx.stalled = 1u; /* the byte stays in the register until a slot is free */
            break;
        }
        b = UART_DATA & 0xFFu;
        if (b == '\r') {
            if (n != 0u) {
                rx.n[head & (RXL - 1u)] = (uint8_t)n;
                head++;
                n = 0u;
            }
        } else if (n < RXL_LEN) {
            if (b != '\n') {
                rx.buf[head & (RXL - 1u)][n++] = (uint8_t)b;
            }
        } else {
            n = RXL_LEN + 1u; /* too long: answered BEL at its CR */
        }
    }
    rx.fill = n;
    rx.head = head;
}

static void uart_init(void)
{
    UART_BAUDDIV = 16u; /* the smallest divider the CMSDK UART takes (QEMU paces nothing) */
    UART_CTRL = 0x1u | 0x2u | 0x8u;
    NVIC_ISER0 = 1u << UART0_RX_IRQ;
}

/* The queued bytes out, as many as the UART takes. */
static void uart_tx(void)
{
    const uint8_t *p;
    uint32_t n, i;
    while ((n = slcan_tx_chunk(&p)) != 0u) {
        for (i = 0u; i < n && (UART_STATE & 1u) == 0u; ++i) {
            UART_DATA = p[i];
        }
        slcan_tx_consume(i);
        if (i < n) {
            return; /* the UART is full */
        }
    }
}

/* The next complete line to the SLCAN module: 1 with a frame in *frame, 0 when the line was a command
 * (answered) or there is none (-1). */
static int line_take(ap_can_frame_t *frame)
{
    uint32_t t = rx.tail, k;
    int got;
    if (t == rx.head) {
        return -1;
    }
    k = t & (RXL - 1u);
    got = slcan_line(rx.buf[k], rx.n[k], frame);
    rx.tail = t + 1u;
    if (rx.stalled != 0u) {
        rx.stalled = 0u;
        NVIC_ISPR0 = 1u << UART0_RX_IRQ; /* the byte left in the register: fetched now */
    }
    return got;
}

/* ---- CAN through SLCAN ---- */
int ap_hal_can_init(void) { return 0; }

int ap_hal_can_send(const ap_can_frame_t *frame)
{
    int r = slcan_can_send(frame);
    uart_tx();
    return r;
}

#if AP_N0183
/* ---- UART1: NMEA 0183 in (QEMU's second -serial), a line at a time ----
 * The receive interrupt gathers each line up to its LF in a slot; a line too long for its slot keeps its
 * first N1_LEN characters, the last made a non-CR byte, so that the parser counts it n0183.too_long. With
 * every slot full the byte stays in the UART (QEMU takes no more from the socket) until a line is read. */
#define UART1_BASE 0x40005000u
#define U1_DATA REG(UART1_BASE + 0x00u)
#define U1_STATE REG(UART1_BASE + 0x04u)
#define U1_CTRL REG(UART1_BASE + 0x08u)
#define U1_INTSTATUS REG(UART1_BASE + 0x0Cu)
#define U1_BAUDDIV REG(UART1_BASE + 0x10u)
#define UART1_RX_IRQ 2u
static volatile uint8_t n1_on, n1_stalled;
#define n1 (boot_ram.n1)

void uart1_rx_handler(void);
void uart1_rx_handler(void)
{
    uint32_t head = n1.head, n = n1.fill;
    U1_INTSTATUS = 2u;
    while ((U1_STATE & 2u) != 0u) {
        char *slot = n1.buf[head % N1_SLOTS];
        uint32_t b;
        if (head - n1.tail >= N1_SLOTS) {
            n1_stalled = 1u;
            break;
        }
        b = U1_DATA & 0xFFu;
        if (b == '\n') {
            if (n != 0u) { /* an empty line is no line */
                n1.n[head % N1_SLOTS] = (uint8_t)n;
                head++;
                n = 0u;
            }
        } else if (n < N1_LEN) {
            slot[n++] = (char)b;
        } else {
            slot[N1_LEN - 1u] = '~'; /* too long: not stripped as a CR */
        }
    }
    n1.fill = n;
    n1.head = head;
}

static void n0183_start(void)
{
    n1.head = n1.tail = n1.fill = 0u; /* the command line's bytes are not read again */
    U1_BAUDDIV = 16u;
    U1_CTRL = 0x2u | 0x8u; /* receive and its interrupt */
    NVIC_ISER0 = 1u << UART1_RX_IRQ;
    n1_on = 1u;
}

unsigned ap_hal_n0183_read(char *buf, unsigned max)
{
    uint32_t t = n1.tail, k, len, i;
    if (!n1_on || t == n1.head) {
        return 0u;
    }
    k = t % N1_SLOTS;
    len = n1.n[k] < max ? n1.n[k] : max;
    for (i = 0u; i < len; ++i) {
        buf[i] = n1.buf[k][i];
    }
    n1.tail = t + 1u;
    if (n1_stalled) {
        n1_stalled = 0u;
        NVIC_ISPR0 = 1u << UART1_RX_IRQ;
    }
    return len;
}
#endif

/* the node's wait inside a poll (the marker wait): the queued bytes out, then asleep until a line of UART1
 * is complete or SysTick wraps (the wait's timeout is read from the clock), as the main loop sleeps */
void ap_hal_idle(void)
{
#if AP_N0183
    uart_tx();
    sleep_while_idle(&n1.head, &n1.tail, systick_wraps);
#endif
}

#if !AP_N0183
/* NMEA 0183 in: the image without the port (AP_N0183 0: the all-NMEA 2000 wiring) */
unsigned ap_hal_n0183_read(char *buf, unsigned max)
{
    (void)buf;
    (void)max;
    return 0u;
}
#endif

int ap_hal_can_receive(ap_can_frame_t *frame)
{
    int got;
    while ((got = line_take(frame)) == 0) {
    }
    return got > 0;
}

/* ---- non-volatile storage: a host file (semihosting) mirrored in RAM ---- */
#define NV_SIZE 128u
static uint8_t nv[NV_SIZE];
static int nv_fd = -1;
static uint32_t nv_writes, nv_tear_at;

static void nv_init(void)
{
    const char *path = ap_board_option("nv");
    uint32_t i;
    for (i = 0u; i < NV_SIZE; ++i) {
        nv[i] = 0xFFu;
    }
    nv_tear_at = (uint32_t)parse_u64(ap_board_option("nv-tear")); /* the one number parser */
    if (path == 0) {
        return;
    }
    uint32_t n = 0u;
    while (path[n] != '\0') {
        ++n;
    }
    uint32_t blk[3] = {(uint32_t)(uintptr_t)path, 3u /* "r+b" */, n};
    nv_fd = semihost(SYS_OPEN, blk);
    if (nv_fd == -1) {
        blk[1] = 7u; /* "w+b": a new, erased image */
        nv_fd = semihost(SYS_OPEN, blk);
        if (nv_fd == -1) {
            ap_board_log("pil-board: cannot open the --nv file; settings in RAM only\n");
            return;
        }
    }
    uint32_t fl[1] = {(uint32_t)nv_fd};
    int len = semihost(SYS_FLEN, fl);
    if (len > 0) {
        uint32_t want = (uint32_t)len < NV_SIZE ? (uint32_t)len : NV_SIZE;
        uint32_t sk[2] = {(uint32_t)nv_fd, 0u};
        uint32_t rd[3] = {(uint32_t)nv_fd, (uint32_t)(uintptr_t)nv, want};
        if (semihost(SYS_SEEK, sk) != 0 || semihost(SYS_READ, rd) != 0) {
            for (i = 0u; i < NV_SIZE; ++i) {
                nv[i] = 0xFFu; /* a device error reads as erased */
            }
        }
    }
    if (len < (int)NV_SIZE) {
        /* a new or short image: the erased rest written out, as FileEeprom pads it */
        uint32_t sk[2] = {(uint32_t)nv_fd, 0u};
        uint32_t wr[3] = {(uint32_t)nv_fd, (uint32_t)(uintptr_t)nv, NV_SIZE};
        if (semihost(SYS_SEEK, sk) != 0 || semihost(SYS_WRITE, wr) != 0) {
            ap_board_log("pil-board: cannot write the --nv file\n");
        }
    }
}

uint16_t ap_hal_nv_size(void) { return (uint16_t)NV_SIZE; }

int ap_hal_nv_read(uint16_t offset, uint8_t *buf, uint16_t n)
{
    uint32_t i;
    if ((uint32_t)offset + n > NV_SIZE) {
        return -1;
    }
    for (i = 0u; i < n; ++i) {
        buf[i] = nv[offset + i];
    }
    return 0;
}

int ap_hal_nv_write(uint16_t offset, const uint8_t *buf, uint16_t n)
{
    uint32_t i, keep = n;
    if ((uint32_t)offset + n > NV_SIZE) {
        return -1;
    }
    nv_writes++;
    if (nv_tear_at != 0u && nv_writes == nv_tear_at) {
        keep = n / 2u; /* power fails half way through the write */
    }
    for (i = 0u; i < keep; ++i) {
        nv[offset + i] = buf[i];
    }
    if (nv_fd != -1) {
        uint32_t sk[2] = {(uint32_t)nv_fd, offset};
        uint32_t wr[3] = {(uint32_t)nv_fd, (uint32_t)(uintptr_t)&nv[offset], keep};
        if (semihost(SYS_SEEK, sk) != 0 || (keep != 0u && semihost(SYS_WRITE, wr) != 0)) {
            return -1;
        }
    }
    if (keep != n) {
        ap_board_log("pil-board: power lost during a settings write (--nv-tear)\n");
        sh_exit(3u);
    }
    return 0;
}

/* ---- counters, printed on the SLCAN close ---- */
static uint64_t boot_counts, max_wake_counts;
static uint32_t wakes, ticks, app_ticks;
/* weak: a board test links the stub application, which has no counters */
extern uint32_t ap_app_counters[AP_CNT_COUNT] __attribute__((weak));
extern const char *ap_app_counter_name(int i) __attribute__((weak));

static char *put_u(char *p, uint64_t v)
{
    char tmp[20];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    while (n > 0) {
        *p++ = tmp[--n];
    }
    return p;
}

static char *put_s(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    return p;
}

void slcan_on_close(void)
{
    const slcan_stats_t *s = slcan_stats();
    char out[320];
    char *p = out;
    /* the board's counters as values, in the order of firmware/pil.py BOARD_COUNTERS (no key strings in
     * the flash): busy, max_wake, counts_per_ms, wakes, timer_ticks, the SLCAN line's rx/tx frames,
     * rx/tx dropped, not_extended, bad_lines, uart_overruns, nv_writes, app_ticks */
    const uint64_t v[] = {ap_board_now() - boot_counts - idle_counts, max_wake_counts, COUNTS_PER_MS, wakes,
                          ticks, s->rx_frames, s->tx_frames, s->rx_dropped, s->tx_dropped, s->not_extended,
                          s->bad_lines, uart_overruns, nv_writes, app_ticks};
    p = put_s(p, "pil-board: [");
    for (unsigned i = 0u; i < sizeof v / sizeof v[0]; ++i) {
        if (i > 0u) {
            p = put_s(p, ", ");
        }
        p = put_u(p, v[i]);
    }
    p = put_s(p, "]\n");
    *p = '\0';
    ap_board_log(out);
#ifdef AP_STACK_PAINT
    {
        extern uint32_t __stack_bottom, __stack;
        const uint32_t *w = &__stack_bottom;
        while (*w == 0xDEADBEEFu) {
            ++w;
        }
        p = put_s(out, "pil-board: stack used ");
        p = put_u(p, (uint64_t)((uintptr_t)&__stack - (uintptr_t)w));
        p = put_s(p, " B\n");
        *p = '\0';
        ap_board_log(out);
    }
#endif
    /* the application's counters, when it has them (the stub has none): their values in the order of
     * AP_APP_COUNTERS (the image has no names: firmware/pil.py names them), or by name */
    if (ap_app_counters != 0 && ap_app_counter_name == 0) {
        ap_board_log("pil-app: [");
        for (int i = 0; i < AP_CNT_COUNT; ++i) {
            p = out;
            if (i > 0) {
                p = put_s(p, ", ");
            }
            p = put_u(p, ap_app_counters[i]);
            *p = '\0';
            ap_board_log(out);
        }
        ap_board_log("]\n");
    } else if (ap_app_counters != 0) {
        ap_board_log("pil-app: {");
        for (int i = 0; i < AP_CNT_COUNT; ++i) {
            p = out;
            if (i > 0) {
                p = put_s(p, ", ");
            }
            p = put_s(p, "\"");
            p = put_s(p, ap_app_counter_name(i));
            p = put_s(p, "\": ");
            p = put_u(p, ap_app_counters[i]);
            *p = '\0';
            ap_board_log(out);
        }
        ap_board_log("}\n");
    }
}

/* ---- main loop ---- */
int main(void);
int main(void)
{
    cmdline_read();
    slcan_init();
    nv_init();
    SYST_RVR = systick_reload;
    SYST_CVR = 0u;
    SYST_CSR = 7u; /* free-running until the application starts the task timer */
    uart_init();
    /* the node powers on when the line opens (the host's O): until then there is no bus to claim on */
    while (slcan_stats()->open == 0u) {
        ap_can_frame_t f;
        /* up to the O: the frames after it wait in their slots for the node */
        while (slcan_stats()->open == 0u && line_take(&f) >= 0) {
        }
        uart_tx();
        if (slcan_stats()->open == 0u) { /* open: boots at once */
            sleep_while_idle(&rx.head, &rx.tail, systick_wraps);
        }
    }
    ap_app_boot();
#if AP_N0183
    n0183_start(); /* the command line is read: its RAM becomes the port's line slots */
#endif
    boot_counts = ap_board_now();
    idle_counts = 0u; /* busy and idle from here */
    uint32_t wraps_seen = systick_wraps;
    for (;;) {
        /* Sleep while there is nothing to do: no complete line, no SysTick wrap (the task timer's tick
         * comes with one), nothing queued out */
        sleep_while_idle(&rx.head, &rx.tail, wraps_seen);
        /* the work: the node polls (lines into frames, lockstep steps), the timer's tick, bytes out; the
         * node's own waits asleep (ap_hal_idle) are not the wake-up's work */
        uint64_t i0 = idle_counts;
        uint32_t w0 = systick_wraps, c0 = SYST_CVR;
        int more;
        wraps_seen = w0;
        do {
            int stepped = ap_app_poll();
            more = rx.head != rx.tail; /* the poll stopped at its message queue: lines still wait */
            if (stepped > 0) {
                app_ticks += (uint32_t)stepped;
            }
            if (tick_pending != 0u) {
                tick_pending = 0u;
                in_tick = 1u;
                ap_task_tick();
                in_tick = 0u;
                ticks++;
                more = 1; /* the node steps in its next poll */
            }
            uart_tx();
        } while (more);
        wakes++;
        uint32_t w1 = systick_wraps, c1 = SYST_CVR;
        uint64_t busy = (uint64_t)(w1 - w0) * ((uint64_t)systick_reload + 1u) + c0 - c1 - (idle_counts - i0);
        if (busy > max_wake_counts) {
            max_wake_counts = busy;
        }
    }
}

/* ---- reset and vectors ---- */
#include "cortexm_crt0.h"
void reset_handler(void);
void fault_handler(void);

#ifdef AP_STACK_PAINT
extern uint32_t __stack_bottom;
#endif
void reset_handler(void)
{
#ifdef AP_STACK_PAINT /* a measurement build: the stack's untouched words reported at the SLCAN close */
    for (volatile uint32_t *w = &__stack_bottom; w < &__stack - 64; ++w) {
        *w = 0xDEADBEEFu;
    }
#endif
    crt0_init();
    (void)main();
    sh_exit(0u);
}

void fault_handler(void)
{
    ap_board_log("pil-board: fault\n");
    sh_exit(4u);
}

__attribute__((section(".vectors"), used)) static void (*const vector_table[16 + 1 + 2 * AP_N0183])(void) = {
    (void (*)(void))(&__stack), /* initial SP */
    reset_handler,              /* reset */
    fault_handler,              /* NMI */
    fault_handler,              /* HardFault */
    fault_handler,              /* MemManage */
    fault_handler,              /* BusFault */
    fault_handler,              /* UsageFault */
    0, 0, 0, 0,                 /* reserved */
    fault_handler,              /* SVCall */
    fault_handler,              /* DebugMon */
    0,                          /* reserved */
    fault_handler,              /* PendSV */
    systick_handler,            /* SysTick */
    uart0_rx_handler,           /* IRQ 0: UART0 receive */
#if AP_N0183
    fault_handler,              /* IRQ 1: UART0 transmit (not enabled) */
    uart1_rx_handler,           /* IRQ 2: UART1 receive, NMEA 0183 */
#endif
};
