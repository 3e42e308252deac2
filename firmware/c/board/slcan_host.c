/* The SLCAN module on the host, for its unit tests (tests/firmware/test_pil_board.py, through ctypes):
 * the board's close hook counts, and a call drains the queued bytes. make slcan-host ->
 * build/host/libslcan.so. */
#include "slcan.h"

uint32_t slcan_host_closes;

void slcan_on_close(void) { slcan_host_closes++; }

/* Copy up to n queued bytes into out; returns how many. */
uint32_t slcan_host_drain(uint8_t *out, uint32_t n);
uint32_t slcan_host_drain(uint8_t *out, uint32_t n)
{
    uint32_t i = 0u;
    while (i < n && slcan_tx_pending() != 0u) {
        out[i++] = slcan_tx_take();
    }
    return i;
}
