/* A stub application for testing a board without the firmware: every frame received is sent back
 * unchanged, and each timer tick sends a heartbeat (126993) from address 0xFE whose first byte counts
 * the ticks, with the overrun flag in byte 1. Built as build/pil/stub.elf (make pil-stub). */
#include "ap_board.h"
#include "ap_hal.h"

static uint8_t count;

void ap_app_boot(void)
{
    const char *ts = ap_board_option("ts-ms");
    uint16_t ms = 100u;
    if (ts != 0) {
        ms = 0u;
        while (*ts >= '0' && *ts <= '9') {
            ms = (uint16_t)(ms * 10u + (uint16_t)(*ts - '0'));
            ++ts;
        }
    }
    (void)ap_hal_can_init();
    (void)ap_hal_timer_start(ms);
}

void ap_app_poll(void)
{
    ap_can_frame_t f;
    while (ap_hal_can_receive(&f) != 0) {
        (void)ap_hal_can_send(&f);
    }
}

void ap_task_tick(void)
{
    ap_can_frame_t f = {(7u << 26) | (126993u << 8) | 0xFEu, 8u, {0}};
    uint32_t i;
    f.data[0] = count++;
    f.data[1] = ap_hal_timer_overrun();
    for (i = 2u; i < 8u; ++i) {
        f.data[i] = 0xFFu;
    }
    (void)ap_hal_can_send(&f);
}
