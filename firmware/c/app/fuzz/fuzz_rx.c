/* libFuzzer target: the C node's receive path (frames, fast packet, network management, the HAL's
 * decoding and validation, the lockstep time handling) on the host test board. Every value that reaches
 * the core is checked against the HAL's contract (ap_hal.h: only valid, in-range samples and commands):
 * anything else aborts, and the sanitizers catch the rest.
 *
 * Input: byte 0 = mode (bit 0 lockstep, bit 1 accept any source, bit 2 a valid settings slot in the
 * store, bit 3 a torn one beside it; with bit 2, slot A's 64 bytes follow), then frames of 13 bytes each
 * (fixed, so that a mutation stays in its field): 4 bytes identifier (little endian), 1 byte (bits 0-3 the
 * length, capped at 8; bit 7: poll after this frame, the end of a batch), 8 data bytes. Mode bit 4: heading
 * and speed from NMEA 0183 (the second UART); a record whose identifier has its top 3 bits set (no CAN
 * identifier has) carries up to 8 bytes of an NMEA 0183 line instead, a LF ending the line (or 96 bytes).
 * Built by `make -C firmware/c fuzz` (clang -fsanitize=fuzzer,address,undefined); run by firmware/c/run-fuzz. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ap_app.h"
#include "ap_app_tables.h"

void host_reset(void);
void host_set_params(uint8_t lockstep, uint8_t address, uint32_t unique, uint8_t any, uint8_t n_names,
                     const uint64_t *names, uint8_t n_addrs, const uint8_t *addrs);
int host_push(uint32_t id, uint8_t len, const uint8_t *data);
int host_push_line(const char *s, unsigned n);
void host_set_n0183(uint8_t on);
void host_tx_clear(void);
void host_set_millis(uint32_t ms);
uint8_t *host_nv(void);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* the core's step, wrapped (the fuzz build renames the application's call: -Dap_step=fuzz_checked_step) */
void fuzz_checked_step(const ap_config_t *cfg, ap_state_t *st, const ap_inputs_t *in, ap_outputs_t *out);

#define CHECK(c) do { if (!(c)) { __builtin_trap(); } } while (0)

void fuzz_checked_step(const ap_config_t *cfg, ap_state_t *st, const ap_inputs_t *in, ap_outputs_t *out)
{
    int32_t a = in->cmd_arg;
    CHECK(in->heading <= AP_HAL_HEADING_MAX);
    CHECK(in->rot >= -AP_HAL_ROT_MAX && in->rot <= AP_HAL_ROT_MAX);
    CHECK(in->stw <= AP_HAL_STW_MAX);
    CHECK(in->rudder >= -AP_HAL_RUDDER_MAX && in->rudder <= AP_HAL_RUDDER_MAX);
    CHECK(in->heading_fresh <= 1u && in->rot_fresh <= 1u && in->stw_fresh <= 1u && in->rudder_fresh <= 1u);
    CHECK(in->overrun <= 1u);
    /* the plotter's track (129283 / 129284) */
    CHECK(in->xte >= -AP_HAL_XTE_MAX && in->xte <= AP_HAL_XTE_MAX);
    CHECK(in->btk <= AP_HAL_HEADING_MAX && in->bwp <= AP_HAL_HEADING_MAX);
    CHECK(in->dwp >= 0 && in->dwp <= AP_HAL_DIST_MAX);
    CHECK(in->bnx <= AP_HAL_HEADING_MAX && in->bnx_ok <= 1u && in->arrival <= 3u);
    CHECK(in->bnx_ok || in->bnx == 0u); /* the next leg (the route, 129285): 0 when not known */
    CHECK(in->xte_fresh <= 1u && in->nav_fresh <= 1u);
    switch (in->cmd) {
    case AP_CMD_NONE: case AP_CMD_ENGAGE: case AP_CMD_STANDBY: case AP_CMD_ACK: case AP_CMD_NAV:
        CHECK(a == 0);
        break;
    case AP_CMD_SET_HEADING: case AP_CMD_SET_HEADING_STBD: case AP_CMD_SET_HEADING_PORT:
        CHECK(a >= 0 && a <= AP_HAL_HEADING_MAX);
        break;
    case AP_CMD_SET_RUDDER_LIMIT: CHECK(a >= 0 && a <= AP_HAL_RUDDER_MAX); break;
    case AP_CMD_SET_OFF_HEADING_LIMIT: CHECK(a >= 0 && a <= AP_HEADING_HALF); break;
    case AP_CMD_SET_ROT: CHECK(a > 0 && a <= AP_HAL_ROT_MAX); break;
    case AP_CMD_SET_RADIUS: CHECK(a >= AP_HAL_RADIUS_MIN && a <= AP_HAL_RADIUS_MAX); break;
    case AP_CMD_SET_TURN_MODE: CHECK(a == AP_TURN_RATE || a == AP_TURN_RADIUS); break;
    case AP_CMD_CHANGE_HEADING: case AP_CMD_TRIAL: CHECK(a >= -32768 && a <= 32767); break;
    default: CHECK(0); /* a command the NMEA 2000 HAL never gives (override, off-heading delay) */
    }
    ap_step(cfg, st, in, out);
    CHECK(out->mode <= AP_MODE_NAV);
}

static char line[96];
static unsigned line_n;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t i = 1u;
    uint8_t mode;
    uint32_t ms = 0u;
    if (size < 1u) {
        return 0;
    }
    mode = data[0];
    host_reset();
    {
        static const uint64_t names[1] = {0xC0508C00FA0C0001ull}; /* the stand's panel */
        static const uint8_t addrs[1] = {30u};
        host_set_params((uint8_t)(mode & 1u), 20u, 0x0A0001u, (uint8_t)((mode >> 1) & 1u), 1u, names, 1u, addrs);
    }
    if (mode & 4u) {
        /* slot A from the input's next 64 bytes (the corpus's seeds carry valid slots: a slot with a bad
         * CRC is ignored, one with a good CRC is used, whatever its values) */
        uint8_t *nv = host_nv();
        size_t k;
        for (k = 0u; k < 64u && i < size; ++k) {
            nv[k] = data[i++];
        }
        if (mode & 8u) {
            memcpy(nv + 64, nv, 32u); /* a torn copy in B */
        }
    }
    if (mode & 16u) {
        host_set_n0183(1u);
    }
    ap_app_boot();
    host_tx_clear();
    line_n = 0u;
    while (i + 13u <= size) {
        uint32_t id = (uint32_t)data[i] | ((uint32_t)data[i + 1u] << 8) | ((uint32_t)data[i + 2u] << 16) |
                      ((uint32_t)data[i + 3u] << 24);
        uint8_t ctl = data[i + 4u];
        uint8_t len = (uint8_t)(ctl & 0x0Fu);
        if (len > 8u) {
            len = 8u;
        }
        if ((id & 0xE0000000u) == 0xE0000000u) { /* NMEA 0183 text */
            uint8_t k;
            for (k = 0u; k < len; ++k) {
                char c = (char)data[i + 5u + k];
                line[line_n++] = c;
                if (c == '\n' || line_n == sizeof line) {
                    (void)host_push_line(line, line_n);
                    line_n = 0u;
                }
            }
        } else {
            (void)host_push(id, len, data + i + 5u);
        }
        i += 13u;
        if (ctl & 0x80u) {
            ms += 100u;
            host_set_millis(ms);
            if (!(mode & 1u)) {
                ap_task_tick();
            }
            (void)ap_app_poll();
            host_tx_clear();
        }
    }
    ms += 100u;
    host_set_millis(ms);
    if (!(mode & 1u)) {
        ap_task_tick();
    }
    (void)ap_app_poll();
    host_tx_clear();
    return 0;
}
