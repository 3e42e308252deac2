/* The autopilot node in C: the port of firmware/node.py AutopilotNode (service, step, lockstep) on the
 * NMEA 2000 node (ap_n2k.c), the HAL's input (ap_hal_in.c) and the settings store (ap_settings.c), around
 * the control core (ap_core.c). All-NMEA 2000 wiring: heading, rate of turn, speed and rudder feedback
 * from NMEA 2000 (the Python node's --heading-from n2k --speed-from n2k); no NMEA 0183 port.
 *
 *   lockstep   a tick for each System Time 126992 (the plant is the time master), in ap_app_poll, as
 *              AutopilotNode.service: a stale copy (no newer than the last tick, up to 2 s back) and all
 *              but the newest of one batch are dropped; the node's clock is the System Time's seconds.
 *   real time  the timer interrupt (ap_task_tick) marks a tick due; ap_app_poll runs it after draining
 *              the bus (AutopilotNode.run_realtime: service, then step, in one thread); a tick marked due
 *              again before it ran is an overrun (Inputs.overrun on the next tick). */
#include "ap_app_int.h"

#include "ap_core.h"

#define MSGQ_LEN 16u
#define MAX_FRAMES_PER_POLL 4096u
#define STALE_WINDOW 2.0
#define TIME_RES 0.0001
#define U16_MAX_VALID 0xFFFCu
#define U32_MAX_VALID 0xFFFFFFFCu

uint32_t ap_app_counters[AP_CNT_COUNT];

#if AP_COUNTER_NAMES
#define AP_APP_COUNTER_NAME(id, name) name,
static const char *const counter_names[AP_CNT_COUNT] = {AP_APP_COUNTERS(AP_APP_COUNTER_NAME)};
#undef AP_APP_COUNTER_NAME
#endif

static ap_config_t cfg;
static ap_state_t st;
static ap_inputs_t in;
static ap_outputs_t out;
static ap_settings_t settings;
static ap_app_params_t params;

static double t_stepped;
static uint32_t status_acc;
static uint8_t overrun_next;
static uint8_t claims_requested;
static double t_request;
static volatile uint8_t tick_due;
static volatile uint8_t tick_overrun;
static uint32_t ms_last;
static uint64_t ms_total;
#if AP_N0183
static uint32_t marker_waits_failed; /* AutopilotNode.marker_waits_failed */
uint32_t ap_app_marker_waits_failed(void) { return marker_waits_failed; }
#endif

static ap_msg_t msgq[MSGQ_LEN];

#if AP_COUNTER_NAMES
const char *ap_app_counter_name(int i) { return (i >= 0 && i < AP_CNT_COUNT) ? counter_names[i] : ""; }
#endif
uint8_t ap_app_address(void) { return ap_n2k_address(); }
uint8_t ap_app_claimed(void) { return ap_n2k_claimed(); }
const ap_outputs_t *ap_app_outputs(void) { return &out; }
const ap_config_t *ap_app_config(void) { return &cfg; }

/* ---- the clock ---- */

static void realtime_clock(void)
{
    uint32_t m = ap_hal_millis();
    ms_total += (uint32_t)(m - ms_last);
    ms_last = m;
    ap_now = (double)ms_total / 1000.0;
}

/* ---- boot ---- */

/* firmware.design.config.build_design's settings -> Config, on the generated table (its bank and beta are
 * the image's: `autopilot export-c` builds another; Settings.beta and .bank are kept, not applied) or on
 * the board's configuration (ap_app_params_t.config: the host board's blob of another bank) */
static void config_from(const ap_settings_t *s)
{
    enum { RL, OHL, OHD, BETA, HYST, DWELL, ROT, TWO_DOF, BUMPLESS, LAW, WEATHER, GEAR, TURN_MODE, RADIUS,
           XTE_LIMIT, LOOKAHEAD };
    static const int32_t defaults[AP_SET_N_FIELDS] = AP_SET_DEFAULTS;
    uint32_t dwell100;
    cfg = params.config != 0 ? *params.config : ap_config_default_table;
    cfg.hyst = (uint16_t)s->v[HYST];
    /* round(dwell * 0.1 / ts), half to even */
    dwell100 = (uint32_t)s->v[DWELL] * 100u;
    if (cfg.ts_ms > 0u) {
        uint32_t q = dwell100 / cfg.ts_ms, r = dwell100 % cfg.ts_ms;
        if (2u * r > cfg.ts_ms || (2u * r == cfg.ts_ms && (q & 1u))) {
            q++;
        }
        cfg.dwell_ticks = (uint16_t)(q > 0xFFFFu ? 0xFFFFu : q);
    }
    cfg.rudder_limit = (int16_t)s->v[RL];
    cfg.off_heading_limit = (uint16_t)s->v[OHL];
    cfg.off_heading_delay = (uint16_t)s->v[OHD];
    cfg.bumpless = s->v[BUMPLESS] ? 1u : 0u;
    cfg.rot_preset = s->v[ROT];
    cfg.turn_mode = s->v[TURN_MODE] == 1 ? 1u : 0u;
    cfg.radius = (uint16_t)s->v[RADIUS];
    cfg.xte_limit = (uint16_t)s->v[XTE_LIMIT]; /* settings format 5; the core clamps at reset */
    cfg.lookahead = (uint16_t)s->v[LOOKAHEAD];
    cfg.two_dof = s->v[TWO_DOF] ? 1u : 0u;
    cfg.law = s->v[LAW] ? 1u : 0u;
    cfg.weather = (uint8_t)(s->v[WEATHER] < 0 ? 0 : (s->v[WEATHER] > 8 ? 8 : s->v[WEATHER]));
    if (s->v[GEAR] != defaults[GEAR]) {
        uint64_t g = (uint64_t)(s->v[GEAR] < 1 ? 1 : s->v[GEAR]);
        uint64_t x = (g * cfg.ts_ms * AP_ORDER_RATE_K24 + (1ull << 23)) >> 24;
        cfg.order_rate = x < 1u ? 1 : (x > 0x7FFFFFFFu ? 0x7FFFFFFF : (int32_t)x);
    }
}

/* every static of the application to its power-on value */
static void clear(void)
{
    ap_zero(ap_app_counters, sizeof ap_app_counters);
    ap_zero(&cfg, sizeof cfg);
    ap_zero(&st, sizeof st);
    ap_zero(&in, sizeof in);
    ap_zero(&out, sizeof out);
    ap_zero(&settings, sizeof settings);
    ap_zero(&params, sizeof params);
    t_stepped = t_request = 0.0;
    status_acc = 0u;
    overrun_next = claims_requested = 0u;
    tick_due = tick_overrun = 0u;
    ms_last = 0u;
    ms_total = 0u;
#if AP_N0183
    marker_waits_failed = 0u;
#endif
    ap_zero(msgq, sizeof msgq);
    ap_n2k_clear();
    ap_in_clear();
    ap_route_clear();
    ap_settings_clear();
#if AP_N0183
    ap_zero(ap_n0183_markers, sizeof ap_n0183_markers);
    ap_n0183_n_markers = 0u;
#endif
}

void ap_app_boot(void)
{
    uint64_t name;
    int corrupt;
    unsigned i;
    clear();
    params.lockstep = 0u;
    params.preferred_address = AP_DEFAULT_ADDRESS;
    params.unique_number = AP_DEFAULT_UNIQUE;
    params.accept_any = 0u;
    params.n_accept_names = 0u;
    params.n_accept_addrs = 0u;
    params.n0183_sensors = 0u;
    params.wait_marker = 0u;
    params.marker_timeout_ms = 0u;
    for (i = 0u; i < AP_ACCEPT_MAX; ++i) {
        params.accept_names[i] = 0u;
        params.accept_addrs[i] = 0u;
    }
    params.config = 0;
    params.clock_s = 0;
    ap_hal_params(&params);
    if (params.n_accept_names > AP_ACCEPT_MAX) {
        params.n_accept_names = AP_ACCEPT_MAX;
    }
    if (params.n_accept_addrs > AP_ACCEPT_MAX) {
        params.n_accept_addrs = AP_ACCEPT_MAX;
    }
    ap_in_init(&params);
    corrupt = ap_settings_load(&settings);
    config_from(&settings);
    ap_reset(&cfg, &st, corrupt ? (uint8_t)AP_ALARM_SETTINGS_CORRUPT : 0u);
    status_acc = AP_STATUS_PERIOD_MS; /* the first status on the first tick */
    name = (uint64_t)(params.unique_number & 0x1FFFFFu) | ((uint64_t)AP_NAME_MANUFACTURER << 21) |
           ((uint64_t)AP_NAME_FUNCTION << 40) | ((uint64_t)AP_NAME_CLASS << 49) |
           ((uint64_t)AP_NAME_INDUSTRY << 60) | (1ull << 63);
    ap_n2k_init(name, params.preferred_address);
    if (params.lockstep) {
        ap_now = params.clock_s != 0 ? params.clock_s() : 0.0;
    } else {
        ms_last = ap_hal_millis();
        ms_total = 0u;
        realtime_clock();
    }
    (void)ap_hal_can_init();
    ap_n2k_start();
    if (!params.lockstep) {
        (void)ap_hal_timer_start(cfg.ts_ms);
    }
}

/* ---- the task (AutopilotNode.step) ---- */

static void send_order(void)
{
    uint8_t p[8] = {0u, 0xF8u, 0xFFu, 0x7Fu, 0xFFu, 0x7Fu, 0xFFu, 0xFFu}; /* no order */
    if (out.rudder_order_valid) {
        int16_t o = out.rudder_order;
        p[1] = (uint8_t)(0xF8u | (o > 0 ? 1u : (o < 0 ? 2u : 0u)));
        ap_put_u16(p + 2, (uint16_t)o);
    }
    (void)ap_n2k_send_payload(PGN_RUDDER, p, 8u, AP_PRIO_RUDDER);
}

static void put_bits(uint8_t *p, unsigned off, unsigned bits, uint32_t v)
{
    unsigned i;
    if ((off & 7u) + bits <= 8u) { /* within one byte (every field of 127237): one mask */
        unsigned sh = off & 7u;
        uint32_t m = ((1u << bits) - 1u) << sh;
        p[off >> 3] = (uint8_t)((p[off >> 3] & ~m) | ((v << sh) & m));
        return;
    }
    for (i = 0u; i < bits; ++i) {
        unsigned b = off + i;
        uint8_t m = (uint8_t)(1u << (b & 7u));
        if ((v >> i) & 1u) {
            p[b >> 3] = (uint8_t)(p[b >> 3] | m);
        } else {
            p[b >> 3] = (uint8_t)(p[b >> 3] & (uint8_t)~m);
        }
    }
}

/* firmware/hal/outputs.py htc_status_payload */
static void send_status(void)
{
    static const uint8_t steering_mode[6] = {0u, 3u, 3u, 2u, 3u, 5u}; /* NAV (5): track control */
    uint8_t p[21];
    unsigned i;
    uint8_t mode = out.mode;
    int is_auto = mode == AP_MODE_AUTO || mode == AP_MODE_TURN || mode == AP_MODE_NAV;
    int valid = out.rudder_order_valid != 0u;
    int hv = (out.status & AP_STATUS_HEADING_VALID) != 0u;
    int16_t o = out.rudder_order;
    int64_t rot_x = (int64_t)out.rot_preset + 500;
    int64_t rot_q = rot_x / 1000;
    int32_t rad = out.radius;
    if (rot_x % 1000 != 0 && rot_x < 0) {
        rot_q--; /* Python's floor division */
    }
    rot_q = rot_q > 32764 ? 32764 : (rot_q < -32768 ? -32768 : rot_q);
    rad = rad < 0 ? 0 : (rad > 32764 ? 32764 : rad);
    for (i = 0u; i < sizeof p; ++i) {
        p[i] = 0xFFu;
    }
    put_bits(p, 0u, 2u, out.rudder_limit_exceeded ? 1u : 0u);
    put_bits(p, 2u, 2u, out.off_heading_exceeded ? 1u : 0u);
    put_bits(p, 6u, 2u, mode == AP_MODE_OVERRIDE ? 1u : 0u);
    put_bits(p, 8u, 3u, mode < 6u ? steering_mode[mode] : 7u);
    put_bits(p, 11u, 3u, is_auto ? (out.turn_mode == 1u ? 2u : 1u) : 7u);
    put_bits(p, 14u, 2u, 0u);
    put_bits(p, 21u, 3u, valid ? (o > 0 ? 1u : (o < 0 ? 2u : 0u)) : 7u);
    ap_put_u16(p + 3, valid ? (uint16_t)o : 0x7FFFu);
    ap_put_u16(p + 5, is_auto ? out.heading_to_steer : 0xFFFFu);
    ap_put_u16(p + 9, (uint16_t)(out.rudder_limit < 0 ? 0 : out.rudder_limit));
    ap_put_u16(p + 11, out.off_heading_limit);
    ap_put_u16(p + 13, (uint16_t)rad);
    ap_put_u16(p + 15, (uint16_t)(int16_t)rot_q);
    ap_put_u16(p + 17, 0x7FFFu); /* off-track limit: not available */
    ap_put_u16(p + 19, hv ? ap_in_heading() : 0xFFFFu);
    (void)ap_n2k_send_payload(PGN_HTC, p, 21u, AP_PRIO_HTC);
}

/* bus/n2k/proprietary.py encode_alarms: 65302, the 16-bit alarm sets, just before 65300 while a bit above 7
 * is set in either (alarms_wide) */
static void send_alarms(void)
{
    uint8_t p[8];
    if (((out.alarms | out.alarms_unacked) & 0xFF00u) == 0u) {
        return;
    }
    ap_put_u16(p, AP_PROPRIETARY_HEADER);
    ap_put_u16(p + 2, out.alarms);
    ap_put_u16(p + 4, out.alarms_unacked);
    p[6] = 0xFFu;
    p[7] = 0xFFu;
    (void)ap_n2k_send_payload(PGN_ALARMS, p, 8u, AP_PRIO_ALARMS);
}

/* bus/n2k/proprietary.py encode_status */
static void send_status_ext(void)
{
    uint8_t p[8];
    ap_put_u16(p, AP_PROPRIETARY_HEADER);
    p[2] = (uint8_t)((out.mode & 0xFu) | ((out.controller & 0xFu) << 4));
    p[3] = (uint8_t)(out.alarms & 0xFFu); /* cut to the field, as encode_status (bits 8-15: 65302) */
    p[4] = (uint8_t)(out.alarms_unacked & 0xFFu);
    ap_put_u16(p + 5, out.setpoint);
    p[7] = (uint8_t)((uint32_t)out.switches & 0xFFu);
    (void)ap_n2k_send_payload(PGN_STATUS_EXT, p, 8u, AP_PRIO_STATUS_EXT);
}

static void request_claims(void)
{
    ap_in_unknown_source = 0u;
    if (claims_requested && ap_now - t_request < 2.0) {
        return;
    }
    claims_requested = 1u;
    t_request = ap_now;
    (void)ap_n2k_request(PGN_ADDRESS_CLAIM);
}

static void step(void)
{
    ap_in_fill(&in);
    in.overrun = overrun_next;
    overrun_next = 0u;
    ap_step(&cfg, &st, &in, &out);
    CNT(ticks);
    if ((!claims_requested || ap_in_unknown_source) && ap_n2k_claimed()) {
        request_claims();
    }
    if (out.rudder_order_valid || params.lockstep) {
        send_order();
    }
    status_acc += cfg.ts_ms;
    if (status_acc >= AP_STATUS_PERIOD_MS) {
        status_acc -= AP_STATUS_PERIOD_MS;
        send_status();
        send_alarms();
        send_status_ext();
    }
    if (out.settings_dirty) {
        (void)ap_settings_save_from(&settings, &out);
        CNT(settings_saves);
    }
}

void ap_task_tick(void)
{
    if (tick_due) {
        tick_overrun = 1u;
    }
    tick_due = 1u;
}

/* ---- the main loop (AutopilotNode.service) ---- */

static int queued_pgn(uint32_t pgn)
{
    return pgn == PGN_TIME || pgn == PGN_HEADING || pgn == PGN_ROT || pgn == PGN_SPEED || pgn == PGN_RUDDER ||
           pgn == PGN_HTC || pgn == PGN_COMMAND || pgn == PGN_XTE || pgn == PGN_NAV;
}

#if AP_N0183
/* the NMEA 0183 port's lines, as AutopilotNode.read_nmea (at most 64 a call) */
static void read_n0183(void)
{
    char line[96];
    unsigned len, k = 0u;
    while (k++ < 64u && (len = ap_hal_n0183_read(line, sizeof line)) > 0u) {
        ap_n0183_line(line, len);
    }
}

/* AutopilotNode._marker_state: -1 a newer tick's marker has come, 1 tick sid's has (taken, with the older
 * ones), 0 not yet */
static int marker_state(unsigned sid)
{
    unsigned i, found = 0u, n = ap_n0183_n_markers;
    for (i = 0u; i < n; ++i) {
        unsigned d = (ap_n0183_markers[i] + 253u - sid % 253u) % 253u;
        if (d == 0u) {
            found = 1u;
        } else if (d < 127u) {
            return -1;
        }
    }
    if (!found) {
        return 0;
    }
    for (i = 0u; ap_n0183_markers[i] != sid % 253u; ++i) {
    }
    n -= i + 1u; /* the older ones and this one taken */
    for (found = 0u; found < n; ++found) {
        ap_n0183_markers[found] = ap_n0183_markers[found + i + 1u];
    }
    ap_n0183_n_markers = (uint8_t)n;
    return 1;
}

/* AutopilotNode._await_marker: 0 when a newer tick's marker came first (not stepped on); after
 * marker_timeout_ms (1 s) without it the step goes ahead. Between the reads the board idles
 * (ap_hal_idle: wfi until the UART's or SysTick's interrupt), so that the wait is no busy work */
static int await_marker(unsigned sid)
{
    uint32_t t0 = ap_hal_millis(), limit = params.marker_timeout_ms ? params.marker_timeout_ms : 1000u;
    int s;
    while ((s = marker_state(sid)) == 0) {
        if ((uint32_t)(ap_hal_millis() - t0) > limit) {
            marker_waits_failed++;
            return 1;
        }
        ap_hal_idle();
        read_n0183();
    }
    return s > 0;
}
#endif

int ap_app_poll(void)
{
    ap_can_frame_t f;
    unsigned n = 0u, nq = 0u, i;
    int newest = -1;
    int steps = 0;
    if (!params.lockstep) {
        realtime_clock();
    } else if (params.clock_s != 0) {
        ap_now = params.clock_s();
    }
#if AP_N0183
    if (params.n0183_sensors) { /* the NMEA 0183 port first, as AutopilotNode.service (read_nmea) */
        read_n0183();
    }
#endif
    ap_n2k_tick();
    while (n < MAX_FRAMES_PER_POLL) {
        if (nq >= MSGQ_LEN) {
            CNT(msg_queue_full); /* the rest waits in the board's queue for the next poll */
            break;
        }
        if (!ap_hal_can_receive(&f)) {
            break;
        }
        n++;
        if (!params.lockstep) {
            realtime_clock();
        }
        if (ap_n2k_on_frame(&f, &msgq[nq]) && queued_pgn(msgq[nq].pgn)) {
            nq++;
        }
    }
    ap_n2k_tick();
    if (params.lockstep) {
        for (i = 0u; i < nq; ++i) {
            if (msgq[i].pgn == PGN_TIME) {
                newest = (int)i;
            }
        }
    }
    for (i = 0u; i < nq; ++i) {
        const ap_msg_t *m = &msgq[i];
        if (m->pgn != PGN_TIME) {
            ap_in_feed(m);
            continue;
        }
        CNT(time_frames);
        if (!params.lockstep) {
            continue;
        }
        {
            uint16_t date = ap_get_u16(m->data + 2);
            uint32_t tm = ap_get_u32(m->data + 4);
            double t;
            if (tm > U32_MAX_VALID || date > U16_MAX_VALID) {
                CNT(time_na);
                continue;
            }
            t = (double)date * 86400.0 + (double)tm * TIME_RES;
            if (ap_app_counters[AP_CNT_ticks] && 0.0 <= t_stepped - t && t_stepped - t <= STALE_WINDOW) {
                CNT(time_stale);
                continue;
            }
            if ((int)i != newest) {
                CNT(time_superseded);
                continue;
            }
            if (params.clock_s == 0) {
                ap_now = t;
            }
#if AP_N0183
            if (params.wait_marker && params.n0183_sensors && !await_marker(m->data[0])) {
                CNT(time_superseded);
                continue;
            }
#endif
            t_stepped = t;
            step();
            steps++;
        }
    }
    if (!params.lockstep && tick_due) {
        tick_due = 0u;
        if (tick_overrun || ap_hal_timer_overrun()) {
            tick_overrun = 0u;
            overrun_next = 1u;
        }
        realtime_clock();
        step();
        steps++;
    }
    return steps;
}
