/* The hardware abstraction layer: what a board must supply around the control core.
 *
 * The core (ap_core.h) is a pure step function: no I/O, no clock, no interrupts, no storage. Everything
 * that touches the world is declared here and implemented by the board (ArduPilot's AP_HAL in spirit: the
 * logic above, one small layer per board below). The Python node (firmware/node.py, firmware/hal/) is the
 * reference implementation of the same duties on a python-can bus; a board port mirrors it:
 *
 *   timer interrupt (every cfg.ts_ms)    ->  ap_task_tick(): sample inputs, ap_step(), send outputs
 *   CAN receive (interrupt or polled)    ->  decode NMEA 2000 frames into the pending Inputs
 *   CAN transmit                         <-  rudder order 127245, autopilot status, heartbeat, ...
 *   non-volatile storage                 <-> the operator settings (rudder limit, off-heading limit,
 *                                            off-heading delay, preset rate of turn), saved when
 *                                            Outputs.settings_dirty is 1, A/B copies with a CRC
 *
 * Timing contract: ap_step() runs once per period from the timer; a tick that starts before the previous
 * one finished sets Inputs.overrun = 1 on the next tick (the core raises ALARM_TASK_OVERRUN). ap_step()
 * takes a bounded time (no loops over data, docs/porting.md gives the measured instruction count).
 *
 * Input contract (as in docs/architecture.md): the HAL passes only valid, in-range samples; a frame
 * that is malformed, out of range or "not available" (0x7FFF / 0xFFFF in NMEA 2000) is dropped and
 * counted by the HAL, never given to the core. *_fresh = 1 marks a sample received since the previous
 * tick; the core ages stale inputs itself. */
#ifndef AP_HAL_H
#define AP_HAL_H

#include <stdint.h>

#include "ap_core.h"

/* ---- CAN (NMEA 2000 on ISO 11898, 250 kbit/s, 29-bit identifiers) ---- */

typedef struct {
    uint32_t id;     /* 29-bit extended identifier (priority, PGN, source; bus/n2k/ids.py) */
    uint8_t len;     /* 0..8 */
    uint8_t data[8];
} ap_can_frame_t;

/* Start the controller at 250 kbit/s, extended frames, no loopback. 0 on success. */
int ap_hal_can_init(void);
/* Queue one frame for transmission; never blocks. 0 queued, -1 queue full (the caller counts it). */
int ap_hal_can_send(const ap_can_frame_t *frame);
/* Take one received frame if any; never blocks. 1 a frame was taken, 0 none. Called from the task (or
 * the receive interrupt feeds a ring buffer that this drains). */
int ap_hal_can_receive(ap_can_frame_t *frame);

/* ---- the task timer ---- */

/* Start a periodic interrupt every period_ms (cfg.ts_ms, 100 ms for the default bank) that calls
 * ap_task_tick(). 0 on success. */
int ap_hal_timer_start(uint16_t period_ms);
/* 1 if the timer fired again while ap_task_tick() was still running (an overrun), then cleared. */
uint8_t ap_hal_timer_overrun(void);

/* ---- non-volatile storage (the operator settings) ---- */

typedef struct {
    int16_t rudder_limit;       /* 0.0001 rad */
    uint16_t off_heading_limit; /* 0.0001 rad */
    uint16_t off_heading_delay; /* 0.1 s */
    int32_t rot_preset;         /* 3.125e-8 rad/s */
} ap_settings_t;

/* Read the newest valid copy (A/B slots, CRC-checked). 0 read, -1 no valid copy (the core then boots
 * on the defaults of ap_tables.h and raises ALARM_SETTINGS_CORRUPT). */
int ap_hal_nv_load(ap_settings_t *settings);
/* Write the other slot, then make it current; never called from the interrupt (the main loop saves when
 * the task reports Outputs.settings_dirty). 0 written. */
int ap_hal_nv_save(const ap_settings_t *settings);

/* ---- supplied by the application, called by the HAL ---- */

/* The timer interrupt's body: fill the Inputs from what the CAN side decoded since the previous tick,
 * run ap_step(), send the rudder order (when Outputs.rudder_order_valid) and the due status frames. */
void ap_task_tick(void);

#endif
