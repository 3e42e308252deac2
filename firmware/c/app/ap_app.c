/* The autopilot node in C (stub of the seam: the interfaces compile; the node follows). */
#include "ap_app.h"

uint32_t ap_app_counters[AP_CNT_COUNT];

#define AP_APP_COUNTER_NAME(id, name) name,
static const char *const counter_names[AP_CNT_COUNT] = { AP_APP_COUNTERS(AP_APP_COUNTER_NAME) };
#undef AP_APP_COUNTER_NAME

static ap_config_t cfg;
static ap_state_t st;
static ap_outputs_t out;

const char *ap_app_counter_name(int i) { return (i >= 0 && i < AP_CNT_COUNT) ? counter_names[i] : ""; }
uint8_t ap_app_address(void) { return 20u; }
uint8_t ap_app_claimed(void) { return 0u; }
const ap_outputs_t *ap_app_outputs(void) { return &out; }
const ap_config_t *ap_app_config(void) { return &cfg; }

void ap_app_boot(void)
{
    ap_app_params_t p = {0u, 20u, 0x0A0001u, 0u, 0u, {0u}, 0u, {0u}};
    ap_hal_params(&p);
    ap_config_default(&cfg);
    ap_reset(&cfg, &st, 0u);
    (void)ap_hal_can_init();
    if (!p.lockstep) {
        (void)ap_hal_timer_start(cfg.ts_ms);
    }
}

int ap_app_poll(void)
{
    ap_can_frame_t f;
    while (ap_hal_can_receive(&f)) {
        ap_app_counters[AP_CNT_rx_frames]++;
    }
    return 0;
}

void ap_task_tick(void) {}
