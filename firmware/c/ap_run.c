/* Vector runner: steps the C core over an input-vector file and writes its outputs and state per tick.
 * The same source builds for the host (gcc) and for the Cortex-M4 under QEMU (arm-none-eabi-gcc,
 * semihosting: fopen/fread/fwrite/printf reach the host's files and stdout).
 *
 *   ap_run VECTORS OUTPUT [REPEAT]
 *
 * VECTORS (little-endian):   "APVEC01\n", u32 n_ticks, u32 config_bytes (0: the built-in default
 *                            configuration from ap_tables.h), u32 input_bytes, u32 boot_alarms,
 *                            config (wire form), n_ticks x inputs (wire form).
 * OUTPUT:                    "APOUT01\n", u32 n_ticks, u32 output_bytes, u32 state_bytes, u32 0,
 *                            state after ap_reset, then per tick: outputs, state (wire form).
 * REPEAT (default 1):        the input sequence is stepped REPEAT times (each pass from ap_reset) to time
 *                            the step; only the first pass is written.
 *
 * Last line on stdout, one JSON object: ticks stepped, and the step's cost: on the Cortex-M4 instructions
 * counted with SysTick (QEMU -icount shift=0: 1 instruction = 1 ns, SysTick at 25 MHz = 40 instructions
 * per count; every step is timed and the sum divided, the cost of the two SysTick reads is measured and
 * taken off), on the host nanoseconds per step of the whole timed loop.
 * Exit status: 0 done, 2 bad arguments or file, 3 out of memory. */
#if !defined(AP_TARGET_M4) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 199309L
#endif

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ap_core.h"
#include "ap_record.h"

#ifdef AP_TARGET_M4
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
static void timer_start(void)
{
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
}
static inline uint32_t timer_now(void) { return SYST_CVR; }
/* SysTick counts down, 24 bits. */
static inline uint32_t timer_elapsed(uint32_t t0, uint32_t t1) { return (t0 - t1) & 0xFFFFFFu; }
#define TIMER_UNIT 40u /* instructions per SysTick count under -icount shift=0 */
#else
#include <time.h>
static void timer_start(void) {}
static uint64_t host_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}
#endif

static int fail(const char *msg, const char *arg)
{
    printf("ap_run: %s%s%s\n", msg, arg ? ": " : "", arg ? arg : "");
    return 2;
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static ap_config_t cfg;
static ap_state_t state;
static ap_outputs_t out;
static uint8_t wire[1024];

static int write_state_and(FILE *fo, const ap_outputs_t *o)
{
    size_t n = 0, want = 0;
    if (o) {
        ap_record_pack(&ap_record_outputs, o, wire);
        want += ap_record_outputs.wire_size;
        n += fwrite(wire, 1, ap_record_outputs.wire_size, fo);
    }
    ap_record_pack(&ap_record_state, &state, wire);
    want += ap_record_state.wire_size;
    n += fwrite(wire, 1, ap_record_state.wire_size, fo);
    return n == want ? 0 : -1;
}

int main(int argc, char **argv)
{
    FILE *fi, *fo;
    uint8_t hdr[24];
    uint32_t n_ticks, cfg_bytes, in_bytes, t, repeat = 1, pass;
    uint8_t boot_alarms;
    ap_inputs_t *inputs;

    if (argc < 3) {
        return fail("usage: ap_run VECTORS OUTPUT [REPEAT]", NULL);
    }
    if (argc > 3) {
        repeat = (uint32_t)strtoul(argv[3], NULL, 10);
        if (repeat == 0u) {
            return fail("REPEAT must be a positive integer", argv[3]);
        }
    }
    if (ap_record_config.wire_size > sizeof wire || ap_record_state.wire_size > sizeof wire ||
        ap_record_inputs.wire_size > sizeof wire || ap_record_outputs.wire_size > sizeof wire) {
        return fail("record larger than the wire buffer", NULL);
    }
    fi = fopen(argv[1], "rb");
    if (!fi) {
        return fail("cannot open vectors", argv[1]);
    }
    if (fread(hdr, 1, sizeof hdr, fi) != sizeof hdr || memcmp(hdr, "APVEC01\n", 8) != 0) {
        fclose(fi);
        return fail("not a vector file (APVEC01)", argv[1]);
    }
    n_ticks = get_u32(hdr + 8);
    cfg_bytes = get_u32(hdr + 12);
    in_bytes = get_u32(hdr + 16);
    boot_alarms = (uint8_t)get_u32(hdr + 20);
    if (in_bytes != ap_record_inputs.wire_size ||
        (cfg_bytes != 0u && cfg_bytes != ap_record_config.wire_size)) {
        fclose(fi);
        return fail("record sizes in the vector file do not match this build", argv[1]);
    }
    ap_config_default(&cfg);
    if (cfg_bytes) {
        if (fread(wire, 1, cfg_bytes, fi) != cfg_bytes) {
            fclose(fi);
            return fail("truncated configuration", argv[1]);
        }
        ap_record_unpack(&ap_record_config, &cfg, wire);
    }
    inputs = (ap_inputs_t *)malloc(((size_t)n_ticks + 1u) * sizeof(ap_inputs_t));
    if (!inputs) {
        fclose(fi);
        printf("ap_run: out of memory for %lu ticks\n", (unsigned long)n_ticks);
        return 3;
    }
    memset(inputs, 0, ((size_t)n_ticks + 1u) * sizeof(ap_inputs_t));
    for (t = 0; t < n_ticks; ++t) {
        if (fread(wire, 1, in_bytes, fi) != in_bytes) {
            fclose(fi);
            free(inputs);
            return fail("truncated inputs", argv[1]);
        }
        ap_record_unpack(&ap_record_inputs, &inputs[t], wire);
    }
    fclose(fi);

    fo = fopen(argv[2], "wb");
    if (!fo) {
        free(inputs);
        return fail("cannot create output", argv[2]);
    }
    memcpy(hdr, "APOUT01\n", 8);
    put_u32(hdr + 8, n_ticks);
    put_u32(hdr + 12, ap_record_outputs.wire_size);
    put_u32(hdr + 16, ap_record_state.wire_size);
    put_u32(hdr + 20, 0u);
    fwrite(hdr, 1, sizeof hdr, fo);

    timer_start();
#ifdef AP_TARGET_M4
    {
        /* The cost of the timing itself: two back-to-back reads, averaged. */
        uint64_t overhead = 0, total = 0;
        uint32_t max = 0, max_tick = 0, k;
        for (k = 0; k < 1024u; ++k) {
            uint32_t a = timer_now();
            uint32_t b = timer_now();
            overhead += timer_elapsed(a, b);
        }
        for (pass = 0; pass < repeat; ++pass) {
            ap_reset(&cfg, &state, boot_alarms);
            if (pass == 0u && write_state_and(fo, NULL) != 0) {
                fclose(fo);
                return fail("write failed", argv[2]);
            }
            for (t = 0; t < n_ticks; ++t) {
                uint32_t a = timer_now();
                ap_step(&cfg, &state, &inputs[t], &out);
                uint32_t d = timer_elapsed(a, timer_now());
                total += d;
                if (d > max) {
                    max = d;
                    max_tick = t;
                }
                if (pass == 0u && write_state_and(fo, &out) != 0) {
                    fclose(fo);
                    return fail("write failed", argv[2]);
                }
            }
        }
        fclose(fo);
        free(inputs);
        {
            uint64_t steps = (uint64_t)n_ticks * repeat;
            /* counts x 40 instructions, less the reads' own cost, in milli-instructions per step */
            uint64_t gross = total * TIMER_UNIT * 1000u;
            uint64_t over = overhead * TIMER_UNIT * 1000u / 1024u * steps;
            uint64_t milli = steps ? (gross > over ? gross - over : 0u) / steps : 0u;
            printf("{\"target\": \"cortex-m4\", \"ticks\": %lu, \"steps_timed\": %lu, "
                   "\"insns_per_step\": %lu.%03lu, \"insns_per_step_max\": %lu, \"insns_max_tick\": %lu, "
                   "\"timer_overhead_insns\": %lu, \"state_bytes\": %lu, \"config_bytes\": %lu}\n",
                   (unsigned long)n_ticks, (unsigned long)steps, (unsigned long)(milli / 1000u),
                   (unsigned long)(milli % 1000u), (unsigned long)(max * TIMER_UNIT), (unsigned long)max_tick,
                   (unsigned long)(overhead * TIMER_UNIT / 1024u), (unsigned long)sizeof(ap_state_t),
                   (unsigned long)sizeof(ap_config_t));
        }
    }
#else
    {
        uint64_t ns = 0;
        for (pass = 0; pass < repeat; ++pass) {
            uint64_t t0;
            ap_reset(&cfg, &state, boot_alarms);
            if (pass == 0u) {
                if (write_state_and(fo, NULL) != 0) {
                    fclose(fo);
                    return fail("write failed", argv[2]);
                }
                for (t = 0; t < n_ticks; ++t) {
                    ap_step(&cfg, &state, &inputs[t], &out);
                    if (write_state_and(fo, &out) != 0) {
                        fclose(fo);
                        return fail("write failed", argv[2]);
                    }
                }
                continue;
            }
            t0 = host_ns();
            for (t = 0; t < n_ticks; ++t) {
                ap_step(&cfg, &state, &inputs[t], &out);
            }
            ns += host_ns() - t0;
        }
        fclose(fo);
        free(inputs);
        {
            uint64_t steps = (uint64_t)n_ticks * (repeat - 1u);
            uint64_t milli = steps ? ns * 1000u / steps : 0u;
            printf("{\"target\": \"host\", \"ticks\": %lu, \"steps_timed\": %lu, "
                   "\"ns_per_step\": %lu.%03lu, \"state_bytes\": %lu, \"config_bytes\": %lu}\n",
                   (unsigned long)n_ticks, (unsigned long)steps, (unsigned long)(milli / 1000u),
                   (unsigned long)(milli % 1000u), (unsigned long)sizeof(ap_state_t),
                   (unsigned long)sizeof(ap_config_t));
        }
    }
#endif
    return 0;
}
