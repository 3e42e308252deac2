/* The autopilot firmware node in C: the application around the control core (ap_core.c), behind the HAL
 * (ap_hal.h). The port of firmware/node.py AutopilotNode (service, step, lockstep), bus/n2k/node.py +
 * claim.py + fastpacket.py (the NMEA 2000 node), firmware/hal/ (decoding, validation, drop counters,
 * accept-from) and firmware/settings.py (A/B slots, CRC-32). C99, no dynamic memory, no floats.
 *
 * The seam with the board (firmware/c/board/ for QEMU mps2-an386, host/ for the host test board):
 *
 *   int main(void) {
 *       ap_app_boot();              a power-on: every static of the application cleared, settings from
 *                                   ap_hal_nv_*, the configuration, ap_reset, ap_hal_can_init(), the
 *                                   address claim; in real time ap_hal_timer_start(cfg.ts_ms)
 *       for (;;) ap_app_poll();     the main loop (or sleep until a frame or the timer, then poll)
 *   }
 *   SysTick (or the main loop seeing it fire) -> ap_task_tick()   (real time: marks the tick due; the
 *                                   next ap_app_poll steps; in lockstep ap_app_poll steps on System Time)
 *
 * The board supplies everything in ap_hal.h (CAN, timer, non-volatile storage, ap_hal_millis and
 * ap_hal_params). The application never blocks, never allocates, keeps all its state in static RAM. */
#ifndef AP_APP_H
#define AP_APP_H

#include <stdint.h>

#include "ap_hal.h"

/* Boot, as firmware/run_cli.py + AutopilotNode.start: read ap_hal_params(), load the settings (the newer
 * valid of the A/B slots; none valid: the defaults and ALARM_SETTINGS_CORRUPT), build the configuration
 * (the generated ap_config_default_table with the stored runtime settings), ap_reset(), ap_hal_can_init(),
 * send the address claim (the full 64-bit NAME: class 40 function 150, autopilot; unique number from the
 * params), and in real time ap_hal_timer_start(cfg.ts_ms). */
void ap_app_boot(void);

/* The main-loop body, as AutopilotNode.service: drain ap_hal_can_receive (address claims and their
 * contention, ISO requests 59904 answered or NAK'd 59392, fast-packet reassembly, the HAL's decoding and
 * validation into the input latch), the claim's 250 ms wait, the heartbeat 126993; in lockstep run one
 * tick on each System Time 126992 as the Python node does (stale and superseded ones dropped); save the
 * settings when the core flagged them dirty (never from the interrupt). Returns the ticks stepped. */
int ap_app_poll(void);

/* The timer's tick in real time (declared in ap_hal.h too): marks a tick due; the next ap_app_poll runs it
 * after draining the bus (AutopilotNode.run_realtime: service, then step, in one thread), so nothing of
 * the application runs in an interrupt and it needs no locks (call it from the SysTick handler or from
 * the main loop). A tick marked due again before it ran is an overrun (Inputs.overrun on the next tick,
 * as is ap_hal_timer_overrun()). Ignored in lockstep. */
void ap_task_tick(void);

/* ---- read-only views for tests, the board's console and the PIL harness ---- */

/* NMEA 0183 in (a second UART: ap_n0183.c, n0183_in.py's reasons): built with AP_N0183 = 1 (the host test
 * board; a board with the port), left out of the image otherwise (the PIL image's all-NMEA 2000 wiring) */
#ifndef AP_N0183
#define AP_N0183 0
#endif
#if AP_N0183
#define AP_N0183_COUNTERS(X)                                                                            \
    X(heading_empty, "heading.empty") X(heading_nan, "heading.nan") X(heading_status, "heading.status") \
    X(rot_empty, "rot.empty") X(rot_nan, "rot.nan") X(rot_status, "rot.status")                         \
    X(stw_empty, "stw.empty") X(stw_nan, "stw.nan")                                                     \
    X(n0183_too_long, "n0183.too_long") X(n0183_framing, "n0183.framing")                               \
    X(n0183_no_checksum, "n0183.no_checksum") X(n0183_checksum, "n0183.checksum")                       \
    X(n0183_address, "n0183.address") X(n0183_talker, "n0183.talker") X(n0183_fields, "n0183.fields")   \
    X(n0183_unread, "n0183.unread")

#else
#define AP_N0183_COUNTERS(X)
#endif

/* The counters, one array, in the order of AP_APP_COUNTERS below (names for a harness: ap_app_counter_name). */
#define AP_APP_COUNTERS(X)                                                                              \
    /* the HAL's drops (firmware/hal: latch.drops keys) */                                              \
    X(heading_na, "heading.na") X(heading_error, "heading.error") X(heading_reference, "heading.reference") \
    X(heading_stale, "heading.stale") X(heading_range, "heading.range")                                 \
    X(rot_na, "rot.na") X(rot_error, "rot.error") X(rot_stale, "rot.stale") X(rot_range, "rot.range")   \
    X(stw_na, "stw.na") X(stw_error, "stw.error") X(stw_stale, "stw.stale") X(stw_range, "stw.range")   \
    X(rudder_na, "rudder.na") X(rudder_error, "rudder.error") X(rudder_range, "rudder.range")           \
    X(xte_na, "xte.na") X(xte_error, "xte.error") X(xte_terminated, "xte.terminated")                   \
    X(xte_stale, "xte.stale") X(xte_range, "xte.range")                                                 \
    X(nav_na, "nav.na") X(nav_error, "nav.error") X(nav_reference, "nav.reference")                     \
    X(nav_stale, "nav.stale") X(nav_range, "nav.range")                                                 \
    X(route_na, "route.na") X(route_range, "route.range") X(route_full, "route.full")                   \
    AP_N0183_COUNTERS(X)                                                                                \
    X(command_range, "command.range") X(command_unsupported, "command.unsupported")                     \
    X(command_unknown, "command.unknown") X(command_overflow, "command.overflow")                       \
    X(n2k_undecodable, "n2k.undecodable") X(time_stale, "time.stale") X(time_superseded, "time.superseded") \
    X(time_na, "time.na")                                                                               \
    /* accepted samples and commands (latch.accepted) */                                                \
    X(acc_heading, "accepted.heading") X(acc_rot, "accepted.rot") X(acc_stw, "accepted.stw")            \
    X(acc_rudder, "accepted.rudder") X(acc_command, "accepted.command")                                 \
    X(acc_xte, "accepted.xte") X(acc_nav, "accepted.nav") X(acc_route, "accepted.route")                \
    /* commands from sources not accepted (latch.ignored) */                                            \
    X(ign_127237, "ignored.n2k.127237") X(ign_command, "ignored.n2k.command")                           \
    /* the NMEA 2000 node (N2kNode.counters) */                                                         \
    X(rx_frames, "n2k.rx_frames") X(rx_messages, "n2k.rx_messages") X(tx_frames, "n2k.tx_frames")       \
    X(tx_messages, "n2k.tx_messages") X(tx_blocked, "n2k.tx_blocked") X(tx_errors, "n2k.tx_errors")     \
    X(not_for_us, "n2k.not_for_us") X(decode_errors, "n2k.decode_errors")                               \
    X(non_n2k_frames, "n2k.non_n2k_frames") X(own_frames, "n2k.own_frames")                             \
    X(requests_answered, "n2k.requests_answered") X(naks_sent, "n2k.naks_sent")                         \
    X(acks_received, "n2k.acks_received") X(heartbeats_sent, "n2k.heartbeats_sent")                     \
    X(fp_delivered, "n2k.fp_delivered") X(fp_orphan, "n2k.fp_orphan") X(fp_missing, "n2k.fp_missing")   \
    X(fp_duplicate, "n2k.fp_duplicate") X(fp_out_of_order, "n2k.fp_out_of_order")                       \
    X(fp_timeout, "n2k.fp_timeout") X(fp_restarted, "n2k.fp_restarted") X(fp_bad_length, "n2k.fp_bad_length") \
    X(fp_pool_full, "n2k.fp_pool_full")                                                                 \
    X(claims_sent, "n2k.claims_sent") X(contentions_won, "n2k.contentions_won")                         \
    X(contentions_lost, "n2k.contentions_lost") X(address_changes, "n2k.address_changes")               \
    /* the node (AutopilotNode) */                                                                      \
    X(ticks, "node.ticks") X(time_frames, "node.time_frames") X(settings_saves, "node.settings_saves")  \
    X(msg_queue_full, "node.msg_queue_full") X(names_full, "node.names_full")

#define AP_APP_COUNTER_ENUM(id, name) AP_CNT_##id,
enum { AP_APP_COUNTERS(AP_APP_COUNTER_ENUM) AP_CNT_COUNT };
#undef AP_APP_COUNTER_ENUM

extern uint32_t ap_app_counters[AP_CNT_COUNT];
/* The counters' names (1.4 KB of strings): in the harness's builds; the board images leave them out
 * (-DAP_COUNTER_NAMES=0: the board prints the values in this order and firmware/pil.py names them from this
 * header, app_counter_names) */
#ifndef AP_COUNTER_NAMES
#define AP_COUNTER_NAMES 1
#endif
#if AP_COUNTER_NAMES
const char *ap_app_counter_name(int i);
#endif

#if AP_N0183
/* lockstep marker waits that ran out (AutopilotNode.marker_waits_failed; ap_hal_params wait_marker) */
uint32_t ap_app_marker_waits_failed(void);
#endif

/* The node's address (254 when it cannot claim) and 1 once the claim has completed. */
uint8_t ap_app_address(void);
uint8_t ap_app_claimed(void);
/* The core's records (read only outside the application). */
const ap_outputs_t *ap_app_outputs(void);
const ap_config_t *ap_app_config(void);

#endif
