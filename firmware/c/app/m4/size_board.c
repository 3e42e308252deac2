/* The application's image size on the Cortex-M4 (make app-size-image): the core and the application
 * linked with a board that does nothing (every HAL function a stub), its own vector table and reset, no
 * C library start-up. What the image needs beyond a real board's drivers: flash and RAM of the node.
 * The board for QEMU (SLCAN, SysTick, flash) is firmware/c/board/. */
#include <stdint.h>

#include "ap_app.h"

extern uint32_t __data_load, __data_start, __data_end, __bss_start__, __bss_end__, __stack;
int main(void);
void reset_handler(void);

int ap_hal_can_init(void) { return 0; }
int ap_hal_can_send(const ap_can_frame_t *frame) { return frame->len > 8u ? -1 : 0; }
int ap_hal_can_receive(ap_can_frame_t *frame) { (void)frame; return 0; }
unsigned ap_hal_n0183_read(char *buf, unsigned max) { (void)buf; (void)max; return 0u; }
int ap_hal_timer_start(uint16_t period_ms) { (void)period_ms; return 0; }
uint8_t ap_hal_timer_overrun(void) { return 0u; }
uint16_t ap_hal_nv_size(void) { return 128u; }
int ap_hal_nv_read(uint16_t offset, uint8_t *buf, uint16_t n) { (void)offset; (void)buf; (void)n; return -1; }
int ap_hal_nv_write(uint16_t offset, const uint8_t *buf, uint16_t n) { (void)offset; (void)buf; (void)n; return 0; }
uint32_t ap_hal_millis(void) { return *(volatile uint32_t *)0xE000E018u; }
void ap_hal_idle(void) {}
void ap_hal_params(ap_app_params_t *p) { p->lockstep = 1u; }

int main(void)
{
    ap_app_boot();
    for (;;) {
        (void)ap_app_poll();
    }
}

void reset_handler(void)
{
    const uint32_t *src = &__data_load;
    uint32_t *dst = &__data_start;
    while (dst < &__data_end) {
        *dst++ = *src++;
    }
    for (dst = &__bss_start__; dst < &__bss_end__; ++dst) {
        *dst = 0u;
    }
    (void)main();
}

__attribute__((section(".vectors"), used))
static void (*const vector_table[2])(void) = {(void (*)(void))(&__stack), reset_handler};
