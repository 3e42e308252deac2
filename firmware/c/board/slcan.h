/* SLCAN (Lawicel ASCII over a serial line), the device side: what a CANable or USBtin adapter answers.
 *
 * Board-independent: the board feeds the bytes its UART received into slcan_rx_byte() and sends the bytes
 * this module queues (slcan_tx_*). Frames the host transmits (T...) become frames the node receives
 * (slcan_can_receive); frames the node sends (slcan_can_send) go to the host as T... lines. No dynamic
 * memory; ring buffers sized below. Commands (each line ends with CR; LF is ignored):
 *
 *   S0..S8  bit rate (closed only; only S5, 250 kbit/s, is NMEA 2000: the others get BEL)  -> CR
 *   O / L   open (L: listen only, the host cannot transmit)                          -> CR   (BEL if open)
 *   C       close                                                                    -> CR   (BEL if closed)
 *   V / N   hardware+software version "V1016" / serial number "NA386"                -> V1016 CR / NA386 CR
 *   F       status flags (bit0 receive queue full, bit1 transmit queue full, bit3 overrun), then cleared
 *   Z0      time stamps off -> CR (Z1: BEL, time stamps are not supported)
 *   M / m   acceptance code / mask: accepted, every frame passes                     -> CR
 *   Tiiiiiiiil[dd..]  an extended data frame to the bus (open, not listen only)      -> Z CR
 *   tiiil[dd..] / R.. / r..  standard or remote frames: NMEA 2000 has none: counted and dropped -> z CR / Z CR
 *   anything else, a malformed or too long line                                      -> BEL
 *
 * Two ways in: a board hands over whole lines (slcan_line: the mps2-an386 board's UART interrupt cuts the
 * bytes into line slots, and the main loop parses each complete line once, in place), or feeds bytes one
 * by one into the module's own line buffer and frame queue (slcan_rx_byte, slcan_can_receive: the host's
 * unit tests). Hex digits are read through a table (one load a digit) and written through one.
 * Every function is called from the main loop, never from an interrupt. Frames from the node while the
 * channel is closed are dropped and counted (an adapter that is not open delivers nothing). */
#ifndef AP_SLCAN_H
#define AP_SLCAN_H

#include <stdint.h>

#include "ap_hal.h"

#define SLCAN_LINE_MAX 32u   /* the longest command: T + 8 + 1 + 16 = 26 characters */
#define SLCAN_RXQ 16u        /* frames from the host not yet taken by the node (power of two) */
#define SLCAN_TXB 1024u      /* bytes queued for the UART (power of two): 37 frames of 27 bytes */

typedef struct {
    uint32_t rx_frames;     /* T lines taken from the host */
    uint32_t tx_frames;     /* frames sent to the host */
    uint32_t rx_dropped;    /* receive queue full */
    uint32_t tx_dropped;    /* transmit buffer full, or the channel closed */
    uint32_t not_extended;  /* standard and remote frames dropped */
    uint32_t bad_lines;     /* BEL replies */
    uint8_t open;           /* 0 closed, 1 open, 2 listen only */
    uint8_t flags;          /* the F status flags since the last F */
} slcan_stats_t;

/* Reset to closed, empty queues. */
void slcan_init(void);
/* One complete line p[0..n-1] without its CR (n > SLCAN_LINE_MAX: the line was too long, answered BEL).
 * Commands are answered; a T frame while open is answered Z and returned in *frame (1), else 0. */
int slcan_line(const uint8_t *p, uint32_t n, ap_can_frame_t *frame);
/* One byte from the serial line into the module's line buffer; a frame goes to the receive queue (full:
 * refused with BEL and flagged). Returns 1 when the byte ended a line. */
int slcan_rx_byte(uint8_t b);
/* Queue a frame from the node for the host; 0 queued, -1 dropped (closed, buffer full, bad frame). */
int slcan_can_send(const ap_can_frame_t *frame);
/* 1 when the receive queue has room for one more frame: the board feeds bytes only then (the line
 * waits in the UART instead of a frame being dropped). */
int slcan_rx_room(void);
/* Take a frame the host sent; 1 taken, 0 none. */
int slcan_can_receive(ap_can_frame_t *frame);
/* The transmit side: bytes waiting for the UART, the next byte (call only when pending). */
uint32_t slcan_tx_pending(void);
uint8_t slcan_tx_take(void);
/* The pending bytes that lie contiguous in the ring (*p: the first); slcan_tx_consume(n) after n sent. */
uint32_t slcan_tx_chunk(const uint8_t **p);
void slcan_tx_consume(uint32_t n);
/* Counters (read only). */
const slcan_stats_t *slcan_stats(void);
/* Set by the board when the UART overran (a byte lost): reported by F. */
void slcan_note_overrun(void);
/* Called by the module on C after O/L: the board prints its counters (may be empty). */
void slcan_on_close(void);

#endif
