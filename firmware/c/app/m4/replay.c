/* The node on the Cortex-M4 under QEMU (mps2-an386, semihosting): replays a file of frames through the
 * host test board's HAL (app/host/host_board.c, plain memory) and writes every frame the node sends, so
 * that the same input gives the same bytes as on the host (firmware/hal/c_node.py m4_replay), and counts
 * the instructions of each poll with SysTick (QEMU -icount shift=0: 40 instructions per count at 25 MHz).
 *
 *   app_replay INPUT OUTPUT
 *
 * INPUT:  "APRPL01\n", u8 mode (bit 0 lockstep, bit 1 accept any), u8 n (NAMEs accepted, <= 4), n x u64
 *         NAME, then 13-byte frame records: u32 identifier, u8 length | 0x80 at the end of a batch
 *         (the node polls then), 8 data bytes.
 * OUTPUT: per poll: u16 frames sent, then each: u32 identifier, u8 length, 8 data bytes.
 * Last line on stdout, one JSON object: polls, ticks, instructions per poll (mean, max) and per tick
 * (polls that stepped). Exit 0, 2 on a bad file. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "ap_app.h"

void host_reset(void);
void host_set_params(uint8_t lockstep, uint8_t address, uint32_t unique, uint8_t any, uint8_t n_names,
                     const uint64_t *names, uint8_t n_addrs, const uint8_t *addrs);
int host_push(uint32_t id, uint8_t len, const uint8_t *data);
unsigned host_tx_count(void);
const ap_can_frame_t *host_tx_frame(unsigned i);
void host_tx_clear(void);

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define TIMER_UNIT 40u

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static int write_tx(FILE *fo)
{
    unsigned n = host_tx_count(), i;
    uint8_t rec[13];
    rec[0] = (uint8_t)(n & 0xFFu);
    rec[1] = (uint8_t)(n >> 8);
    if (fwrite(rec, 1, 2, fo) != 2) {
        return -1;
    }
    for (i = 0u; i < n; ++i) {
        const ap_can_frame_t *f = host_tx_frame(i);
        rec[0] = (uint8_t)f->id;
        rec[1] = (uint8_t)(f->id >> 8);
        rec[2] = (uint8_t)(f->id >> 16);
        rec[3] = (uint8_t)(f->id >> 24);
        rec[4] = f->len;
        memcpy(rec + 5, f->data, 8);
        if (fwrite(rec, 1, 13, fo) != 13) {
            return -1;
        }
    }
    host_tx_clear();
    return 0;
}

int main(int argc, char **argv)
{
    FILE *fi, *fo;
    uint8_t hdr[10], rec[13], nb[8];
    uint64_t names[4];
    unsigned i, n_names;
    uint32_t polls = 0u, ticks = 0u;
    uint64_t sum = 0u, sum_tick = 0u;
    uint32_t max = 0u, max_tick = 0u, overhead, t0, t1;
    if (argc < 3) {
        printf("usage: app_replay INPUT OUTPUT\n");
        return 2;
    }
    fi = fopen(argv[1], "rb");
    fo = fopen(argv[2], "wb");
    if (!fi || !fo || fread(hdr, 1, 10, fi) != 10 || memcmp(hdr, "APRPL01\n", 8) != 0 || hdr[9] > 4u) {
        printf("app_replay: bad input or output file\n");
        return 2;
    }
    n_names = hdr[9];
    for (i = 0u; i < n_names; ++i) {
        if (fread(nb, 1, 8, fi) != 8) {
            return 2;
        }
        names[i] = (uint64_t)get_u32(nb) | ((uint64_t)get_u32(nb + 4) << 32);
    }
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u;
    t0 = SYST_CVR;
    t1 = SYST_CVR;
    overhead = (t0 - t1) & 0xFFFFFFu;
    host_reset();
    host_set_params((uint8_t)(hdr[8] & 1u), 20u, 0x0A0001u, (uint8_t)((hdr[8] >> 1) & 1u), (uint8_t)n_names,
                    names, 0u, 0);
    ap_app_boot();
    if (write_tx(fo) != 0) {
        return 2;
    }
    while (fread(rec, 1, 13, fi) == 13) {
        uint8_t len = (uint8_t)(rec[4] & 0x0Fu);
        (void)host_push(get_u32(rec), len > 8u ? 8u : len, rec + 5);
        if (rec[4] & 0x80u) {
            uint32_t d;
            int stepped;
            t0 = SYST_CVR;
            stepped = ap_app_poll();
            t1 = SYST_CVR;
            d = ((t0 - t1) & 0xFFFFFFu) - overhead;
            polls++;
            sum += d;
            max = d > max ? d : max;
            if (stepped > 0) {
                ticks += (uint32_t)stepped;
                sum_tick += d;
                max_tick = d > max_tick ? d : max_tick;
            }
            if (write_tx(fo) != 0) {
                return 2;
            }
        }
    }
    fclose(fo);
    fclose(fi);
    printf("{\"polls\": %lu, \"ticks\": %lu, \"instr_per_poll_mean\": %lu, \"instr_per_poll_max\": %lu, "
           "\"instr_per_tick_mean\": %lu, \"instr_per_tick_max\": %lu}\n",
           (unsigned long)polls, (unsigned long)ticks, (unsigned long)(polls ? sum * TIMER_UNIT / polls : 0u),
           (unsigned long)(max * TIMER_UNIT), (unsigned long)(ticks ? sum_tick * TIMER_UNIT / ticks : 0u),
           (unsigned long)(max_tick * TIMER_UNIT));
    return 0;
}
