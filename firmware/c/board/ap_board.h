/* What a board offers the application beyond ap_hal.h, and the main loop's contract.
 *
 * A board file (board/<name>/board.c) implements ap_hal.h and this header and owns main():
 *
 *   board init (clocks, UART or CAN controller, SysTick free-running)
 *   ap_app_boot()                       the application (app/ap_app.h): ap_hal_params(), settings,
 *                                       configuration, ap_reset, claims; ap_hal_can_init() and in real
 *                                       time ap_hal_timer_start(ts_ms)
 *   for (;;) {
 *       the serial line / CAN controller serviced (received bytes into frames, queued bytes out)
 *       ap_app_poll()                   frames received: NMEA 2000 stack, lockstep steps on System Time
 *       if the timer fired: ap_task_tick()   the real-time step (the SysTick interrupt only pends it; a
 *                                       period that ends while ap_task_tick() still runs, or a second one
 *                                       before it ran, is an overrun: ap_hal_timer_overrun())
 *       wait for an interrupt when there is nothing to do
 *   }
 *
 * Nothing of the application runs in an interrupt, so the application needs no locks. */
#ifndef AP_BOARD_H
#define AP_BOARD_H

#include <stdint.h>

/* supplied by the application: ap_app_boot(), ap_app_poll(), ap_task_tick() (app/ap_app.h) */

/* The value of "--NAME VALUE" on the image's command line (QEMU: semihosting, from -append), or 0 when
 * absent (the first of repeated ones). A real board has no command line: it returns 0 (the defaults).
 * ap_hal_params() reads --clock lockstep|realtime, --address N, --unique N|0xN and the repeatable
 * --accept-from name:0xNAME | addr:N | any from it. */
const char *ap_board_option(const char *name);
/* A line for the developer (QEMU: semihosting to QEMU's stdout; a real board: nothing or an ITM port). */
void ap_board_log(const char *text);
/* A free-running time in board clock counts (mps2-an386: 25 MHz SysTick, one count = 40 instructions
 * under QEMU -icount shift=0), for measurements. */
uint64_t ap_board_now(void);
/* Counts per millisecond of ap_board_now(). */
uint32_t ap_board_counts_per_ms(void);

#endif
