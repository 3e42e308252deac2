/* The hardware abstraction layer: what a board must supply around the control core.
 *
 * The core (ap_core.h) is a pure step function: no I/O, no clock, no interrupts, no storage. Everything
 * that touches the world is declared here and implemented by the board (ArduPilot's AP_HAL in spirit: the
 * logic above, one small layer per board below). The Python node is the reference implementation of the
 * same duties on a python-can bus; a board port mirrors it (firmware/node.py AutopilotNode.step for the
 * tick, firmware/hal/n2k_in.py and n0183_in.py for decoding and range checks, firmware/hal/outputs.py for
 * the frames sent, firmware/settings.py for storage):
 *
 *   timer interrupt (every cfg.ts_ms)    ->  ap_task_tick(): sample inputs, ap_step(), send outputs
 *   CAN receive (interrupt or polled)    ->  decode NMEA 2000 frames into the pending Inputs
 *   CAN transmit                         <-  rudder order 127245, autopilot status, heartbeat, ...
 *   non-volatile storage                 <-> the operator settings (firmware/settings.py): read at boot
 *                                            into the configuration, saved when
 *                                            Outputs.settings_dirty is 1 (A/B slots with a CRC)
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

/* ---- NMEA 0183 in (a second UART: the heading and speed sensors' line) ---- */

/* Take one received line (up to its LF; at most max bytes kept, the rest of a longer line dropped by the
 * board) into buf; never blocks. Its length (CR LF included or not), 0 when no whole line is waiting. A
 * board without the port returns 0. */
unsigned ap_hal_n0183_read(char *buf, unsigned max);

/* Sleep until an NMEA 0183 line is waiting (ap_hal_n0183_read would return it) or the timer has ticked
 * (ap_hal_millis may have passed the caller's deadline); at once when a line already waits (checked with
 * the interrupts masked, so that a line completed just before the sleep still wakes it); may return
 * early. The application's wait inside a poll (the lockstep marker wait, AP_N0183: read, check,
 * ap_hal_idle(), again) idles instead of spinning. The MCU boards: wfi (mps2-an386: until its UART1 has a
 * line or SysTick wraps, the time asleep counted as idle as its main loop's; STM32F4: one wfi); a host
 * board: nothing (return at once). */
void ap_hal_idle(void);

/* ---- the task timer ---- */

/* Start a periodic interrupt every period_ms (cfg.ts_ms, 100 ms for the default bank) that calls
 * ap_task_tick(). 0 on success. */
int ap_hal_timer_start(uint16_t period_ms);
/* 1 if the timer fired again while ap_task_tick() was still running (an overrun), then cleared. */
uint8_t ap_hal_timer_overrun(void);

/* ---- non-volatile storage (the operator settings) ----
 * A small byte array (EEPROM, a flash page with wear levelling, FRAM), as firmware/settings.py's Eeprom
 * protocol: read and write blocks at an offset; erased bytes read 0xFF. The A/B slot format above it
 * (magic, version, sequence number, the settings, CRC-32; the newer valid slot wins, a save writes the
 * other slot) is application code: port firmware/settings.py encode_slot / decode_slot / load as they are.
 * Saved when Outputs.settings_dirty is 1, from Outputs.rudder_limit, off_heading_limit,
 * off_heading_delay, rot_preset, turn_mode and radius; never from the timer interrupt. */

/* Bytes available (at least 2 x 64 for the two slots). */
uint16_t ap_hal_nv_size(void);
/* Read n bytes at offset into buf. 0 on success, -1 on a device error (treated as erased). */
int ap_hal_nv_read(uint16_t offset, uint8_t *buf, uint16_t n);
/* Write n bytes at offset and wait until they are durable. 0 on success. */
int ap_hal_nv_write(uint16_t offset, const uint8_t *buf, uint16_t n);

/* ---- the clock and the node's parameters (added for the application, firmware/c/app/) ---- */

/* Milliseconds since boot, monotonic, wrapping at 2^32 (SysTick counts them). The application's clock in
 * real time: the address claim's 250 ms, the heartbeat's 60 s, the fast-packet timeout (750 ms). In
 * lockstep the application's clock is the simulated time of the System Time frames instead. */
uint32_t ap_hal_millis(void);

/* What the board tells the application at boot (the Python node's command line: autopilot run
 * --clock, --address, --unique, --accept-from). A board fills it from its build, a configuration block
 * in flash, or (QEMU) the semihosting command line. */
#define AP_ACCEPT_MAX 4
typedef struct {
    uint8_t lockstep;            /* 1: a tick per System Time 126992 (the plant is the time master);
                                    0: real time, a tick per timer period (ap_task_tick) */
    uint8_t preferred_address;   /* 0..251, 20 as the Python node */
    uint32_t unique_number;      /* the NAME's 21-bit unique number (0x0A0001 as the Python node); a real
                                    board derives it from its chip's unique ID */
    /* accept-from (firmware/hal/accept.py): commands only from these NMEA 2000 sources */
    uint8_t accept_any;          /* 1: every source (a bench; never the default) */
    uint8_t n_accept_names;      /* 0..AP_ACCEPT_MAX */
    uint64_t accept_names[AP_ACCEPT_MAX];  /* by 64-bit NAME (looked up in the claims seen) */
    uint8_t n_accept_addrs;      /* 0..AP_ACCEPT_MAX */
    uint8_t accept_addrs[AP_ACCEPT_MAX];   /* by source address 0..251 */
    /* the configuration the settings store is applied over at boot: 0 (every target board) is the
       generated table of the image (gen/ap_tables.h: ap_config_default_table, its bank, beta and period);
       a board may give another (the host board: a bank's configuration built by firmware/design, loaded
       as a blob by `autopilot run --firmware c`) */
    const ap_config_t *config;
    /* lockstep: 0 (every target board) = the application's clock is the System Time's seconds; else the
       board's clock in seconds, read at boot and before each poll (the host board in a stand's process:
       the stand's simulated clock, as the in-process Python node's; firmware/c_app.py) */
    double (*clock_s)(void);
    uint8_t n0183_sensors;       /* 1: heading, rate of turn and speed from NMEA 0183 (ap_hal_n0183_read;
                                    the Python node's --heading-from n0183 --speed-from n0183: 127250,
                                    127251 and 128259 then ignored); 0: all NMEA 2000 (the default) */
    uint8_t wait_marker;         /* lockstep with n0183_sensors over a link of its own (the Python node's
                                    wait_marker, `autopilot pil --nmea`): before the step on a System Time
                                    of SID s, its tick's sentences are read up to the plant's $PSSTK,s
                                    (at most 1 s, ap_hal_millis); a newer tick's marker first: not stepped
                                    on (time.superseded). 0: no wait (the default) */
    uint16_t marker_timeout_ms;  /* how long that wait lasts at most (0: 1000, the Python node's
                                    marker_timeout; the mps2-an386 board: 5000, the stand's wait for the
                                    MCU's answer, as QEMU's two serial links can drift apart by over a
                                    second on a loaded machine) */
} ap_app_params_t;
/* Fill *p (the application has set every field to its default first: real time, address 20, unique
 * 0x0A0001, accept nothing, config 0: the generated table, clock_s 0: the System Time's clock). */
void ap_hal_params(ap_app_params_t *p);

/* ---- supplied by the application, called by the HAL ---- */

/* The timer's tick (real time), as AutopilotNode.step: the application (firmware/c/app/) marks the tick
 * due and runs it in the next ap_app_poll(), after draining the bus: fill the Inputs from what the CAN side
 * decoded since the previous tick (fresh flags, one operator command), set Inputs.overrun (a tick marked
 * due again before it ran, or ap_hal_timer_overrun()), run ap_step(), send 127245 with the rudder order
 * when Outputs.rudder_order_valid, and every 250 ms the status frames (127237 and the 65300 extension);
 * save the settings when Outputs.settings_dirty. Call it from the timer interrupt or from the main loop. */
void ap_task_tick(void);

/* Boot, as the node does: load the settings (A/B slots), build the configuration (the generated
 * ap_config_default_table with the stored rudder limit, off-heading limit and delay, and rate of turn;
 * a RAM copy of 272 bytes, or keep the table in flash when the defaults are used), ap_reset() with
 * ALARM_SETTINGS_CORRUPT when no valid slot was found, then ap_hal_can_init() and
 * ap_hal_timer_start(cfg.ts_ms).
 * Implemented by firmware/c/app/ (ap_app.h: ap_app_boot, ap_app_poll, ap_task_tick). */

#endif
