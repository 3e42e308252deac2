/* A stub application (the three calls of app/ap_app.h a board makes) for testing a board without the
 * firmware (tests/firmware/test_pil_board.py):
 *   - every frame received is sent back unchanged, except the test commands below;
 *   - each timer tick sends a heartbeat (126993) from address 0xFE: byte 0 counts the ticks, byte 1 is
 *     ap_hal_timer_overrun();
 *   - test commands (extended id 0x1FFFFF00 + op, never an NMEA 2000 PGN of this stand):
 *       op 1  write data[1..n-1] to the storage at offset data[0] (ap_hal_nv_write)
 *       op 2  read 7 bytes at offset data[0]: answered with id 0x1FFFFF82, the 7 bytes after the offset
 *       op 3  make the next tick take data[0] x 10 ms (an overrun for the next heartbeat to show)
 *       op 4  answer with id 0x1FFFFF84: ap_hal_millis() (4 bytes, little endian) and the storage size
 * Built as build/pil/stub.elf (make pil-stub). */
#include "ap_app.h"
#include "ap_board.h"

#define TEST_ID 0x1FFFFF00u

static uint8_t count;
static uint32_t spin_ms;

void ap_app_boot(void)
{
    (void)ap_hal_can_init();
    (void)ap_hal_timer_start(100u);
}

static void answer(uint32_t op, const uint8_t *data, uint8_t n)
{
    ap_can_frame_t f = {TEST_ID | 0x80u | op, n, {0}};
    uint8_t i;
    for (i = 0u; i < n; ++i) {
        f.data[i] = data[i];
    }
    (void)ap_hal_can_send(&f);
}

int ap_app_poll(void)
{
    ap_can_frame_t f;
    while (ap_hal_can_receive(&f) != 0) {
        if ((f.id & 0xFFFFFF00u) != TEST_ID || f.len < 1u) {
            (void)ap_hal_can_send(&f);
            continue;
        }
        uint8_t buf[8] = {0};
        switch (f.id & 0xFFu) {
        case 1u:
            buf[0] = (uint8_t)(ap_hal_nv_write(f.data[0], &f.data[1], (uint16_t)(f.len - 1u)) == 0 ? 0u : 1u);
            answer(1u, buf, 1u);
            break;
        case 2u:
            if (ap_hal_nv_read(f.data[0], buf, 7u) != 0) {
                buf[0] = 0xEEu;
            }
            answer(2u, buf, 7u);
            break;
        case 3u:
            spin_ms = (uint32_t)f.data[0] * 10u;
            break;
        case 4u: {
            uint32_t ms = ap_hal_millis();
            uint16_t size = ap_hal_nv_size();
            buf[0] = (uint8_t)ms;
            buf[1] = (uint8_t)(ms >> 8);
            buf[2] = (uint8_t)(ms >> 16);
            buf[3] = (uint8_t)(ms >> 24);
            buf[4] = (uint8_t)size;
            buf[5] = (uint8_t)(size >> 8);
            answer(4u, buf, 6u);
            break;
        }
        default:
            break;
        }
    }
    return 0;
}

void ap_task_tick(void)
{
    ap_can_frame_t f = {(7u << 26) | (126993u << 8) | 0xFEu, 8u, {0}};
    uint32_t i;
    f.data[0] = count++;
    f.data[1] = ap_hal_timer_overrun();
    for (i = 2u; i < 8u; ++i) {
        f.data[i] = 0xFFu;
    }
    (void)ap_hal_can_send(&f);
    if (spin_ms != 0u) {
        uint32_t t0 = ap_hal_millis();
        while (ap_hal_millis() - t0 < spin_ms) {
        }
        spin_ms = 0u;
    }
}
