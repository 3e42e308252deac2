/* Board support for an STM32F4 (STM32F405/407, Cortex-M4F, 168 MHz, APB1 at 42 MHz) with its bxCAN1 on
 * PB8/PB9 to an NMEA 2000 transceiver: the port of a real board is this one file (and the MEMORY lines of
 * link.ld). Built by `make stm32f4` in CI, never run here (docs/porting.md: how to check it on the bench).
 *
 *   CAN      bxCAN1 at 250 kbit/s (42 MHz / 12 = 3.5 MHz, 1 + 11 + 2 = 14 tq, sample point 86 %), extended
 *            frames, automatic bus-off recovery and retransmission; receive interrupt (FIFO 0) into a ring;
 *            transmit from a ring into the three mailboxes (the mailbox-empty interrupt refills them);
 *            acceptance filters in 32-bit mask mode: every PDU1 frame, and the PDU2 PGNs the firmware
 *            reads (as firmware/pil.py MCU_PGNS and the stand's in-process handles)
 *   timer    SysTick from HCLK / 8 (21 MHz): the task period (cfg.ts_ms), the tick pended to the main
 *            loop, overrun when a period ends before the tick ran or while it runs; ap_hal_millis
 *   storage  flash sector 11 (128 KiB at 0x080E0000, outside the image: link.ld): the 128-byte settings
 *            image, written by erasing the sector and programming it whole (the A/B slots above it survive a power loss mid-write:
 *            firmware/settings.py); a RAM mirror
 *   clocks   HSE 8 MHz crystal -> PLL 168 MHz, 5 flash wait states
 * Register addresses from RM0090 (STM32F405/415/407/417 reference manual); no vendor headers needed. */
#include <stddef.h>
#include <stdint.h>

#include "ap_app.h"
#include "ap_board.h"
#include "ap_hal.h"

#define REG(a) (*(volatile uint32_t *)(a))

/* RCC */
#define RCC_BASE 0x40023800u
#define RCC_CR REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR REG(RCC_BASE + 0x04u)
#define RCC_CFGR REG(RCC_BASE + 0x08u)
#define RCC_AHB1ENR REG(RCC_BASE + 0x30u)
#define RCC_APB1ENR REG(RCC_BASE + 0x40u)
/* flash interface */
#define FLASH_BASE_R 0x40023C00u
#define FLASH_ACR REG(FLASH_BASE_R + 0x00u)
#define FLASH_KEYR REG(FLASH_BASE_R + 0x04u)
#define FLASH_SR REG(FLASH_BASE_R + 0x0Cu)
#define FLASH_CR REG(FLASH_BASE_R + 0x10u)
#define NV_SECTOR 11u          /* the last 128 KiB sector of a 1 MiB part (link.ld keeps code out) */
#define NV_ADDR 0x080E0000u
/* GPIOB */
#define GPIOB_BASE 0x40020400u
#define GPIOB_MODER REG(GPIOB_BASE + 0x00u)
#define GPIOB_AFRH REG(GPIOB_BASE + 0x24u)
/* bxCAN1 */
#define CAN1_BASE 0x40006400u
#define CAN_MCR REG(CAN1_BASE + 0x000u)
#define CAN_MSR REG(CAN1_BASE + 0x004u)
#define CAN_TSR REG(CAN1_BASE + 0x008u)
#define CAN_RF0R REG(CAN1_BASE + 0x00Cu)
#define CAN_IER REG(CAN1_BASE + 0x014u)
#define CAN_BTR REG(CAN1_BASE + 0x01Cu)
#define CAN_TIR(n) REG(CAN1_BASE + 0x180u + 0x10u * (n))
#define CAN_TDTR(n) REG(CAN1_BASE + 0x184u + 0x10u * (n))
#define CAN_TDLR(n) REG(CAN1_BASE + 0x188u + 0x10u * (n))
#define CAN_TDHR(n) REG(CAN1_BASE + 0x18Cu + 0x10u * (n))
#define CAN_RI0R REG(CAN1_BASE + 0x1B0u)
#define CAN_RDT0R REG(CAN1_BASE + 0x1B4u)
#define CAN_RDL0R REG(CAN1_BASE + 0x1B8u)
#define CAN_RDH0R REG(CAN1_BASE + 0x1BCu)
#define CAN_FMR REG(CAN1_BASE + 0x200u)
#define CAN_FM1R REG(CAN1_BASE + 0x204u)
#define CAN_FS1R REG(CAN1_BASE + 0x20Cu)
#define CAN_FFA1R REG(CAN1_BASE + 0x214u)
#define CAN_FA1R REG(CAN1_BASE + 0x21Cu)
#define CAN_FR1(n) REG(CAN1_BASE + 0x240u + 8u * (n))
#define CAN_FR2(n) REG(CAN1_BASE + 0x244u + 8u * (n))
#define CAN1_TX_IRQ 19u
#define CAN1_RX0_IRQ 20u
/* core */
#define NVIC_ISER(n) REG(0xE000E100u + 4u * (n))
#define SCB_CPACR REG(0xE000ED88u)

#define CPU_HZ 168000000u
#define SYSTICK_HZ (CPU_HZ / 8u) /* SysTick from HCLK / 8: 100 ms fits its 24 bits */
#define COUNTS_PER_MS (SYSTICK_HZ / 1000u)
#define APB1_HZ 42000000u

/* ---- clocks ---- */
static void clocks_init(void)
{
    RCC_CR |= 1u << 16; /* HSE on */
    while ((RCC_CR & (1u << 17)) == 0u) {
    }
    /* PLL: HSE / M 8 * N 336 / P 2 = 168 MHz, Q 7 (48 MHz) */
    RCC_PLLCFGR = 8u | (336u << 6) | (0u << 16) | (1u << 22) | (7u << 24);
    RCC_CR |= 1u << 24;
    while ((RCC_CR & (1u << 25)) == 0u) {
    }
    FLASH_ACR = 5u | (1u << 8) | (1u << 9) | (1u << 10); /* 5 wait states, prefetch, I- and D-cache */
    RCC_CFGR = (RCC_CFGR & ~0xFCF3u) | (5u << 10) | (4u << 13) | 2u; /* APB1 /4, APB2 /2, PLL as SYSCLK */
    while (((RCC_CFGR >> 2) & 3u) != 2u) {
    }
}

/* ---- the command line: a real board has none (the application's defaults) ---- */
const char *ap_board_option(const char *name)
{
    (void)name;
    return 0;
}

void ap_board_log(const char *text) { (void)text; /* an ITM/SWO port would go here */ }

void ap_hal_params(ap_app_params_t *p)
{
    /* a bench build sets these at compile time; a product derives the unique number from the chip's ID */
#ifdef AP_BOARD_LOCKSTEP
    p->lockstep = 1u;
#endif
    p->unique_number = (*(volatile uint32_t *)0x1FFF7A10u) & 0x1FFFFFu; /* the 96-bit unique ID's word 0 */
}

/* ---- SysTick (HCLK / 8), 100 ms from reset until the task period is set ---- */
#define SYSTICK_FREE_RUN_MS 100u
#define SYSTICK_CSR_ON 3u /* HCLK / 8, interrupt, enable */
#include "cortexm_systick.h"

/* ---- bxCAN ---- */
#define RXQ 16u
#define TXQ 32u
static ap_can_frame_t rxq[RXQ], txq[TXQ];
static volatile uint32_t rxq_head, rxq_tail, txq_head, txq_tail;
static uint32_t rx_overruns;

/* A 32-bit mask filter bank: id/mask in the IDE form (ExtId << 3 | IDE) */
static void filter(uint32_t bank, uint32_t ext_id, uint32_t ext_mask)
{
    CAN_FR1(bank) = (ext_id << 3) | 4u;
    CAN_FR2(bank) = (ext_mask << 3) | 4u;
}

/* 4 + 10 banks: CAN1's 14 (the reset split of the 28 with CAN2) */
static const uint32_t pdu2_pgns[] = {126992u, 127237u, 127245u, 127250u, 127251u, 128259u, 129283u, 129284u,
                                     129285u, 65301u};

static void can_filters(void)
{
    uint32_t i, n = (uint32_t)(sizeof pdu2_pgns / sizeof pdu2_pgns[0]);
    CAN_FMR |= 1u; /* filter init mode */
    CAN_FM1R = 0u; /* mask mode */
    CAN_FS1R = 0x0FFFFFFFu; /* 32-bit scale */
    CAN_FFA1R = 0u; /* FIFO 0 */
    /* bank 0..3: PDU1 (PF < 240): PF = 0xxx xxxx, 10xx xxxx, 110x xxxx, 1110 xxxx */
    filter(0u, 0x00000000u, 0x00800000u);
    filter(1u, 0x00800000u, 0x00C00000u);
    filter(2u, 0x00C00000u, 0x00E00000u);
    filter(3u, 0x00E00000u, 0x00F00000u);
    for (i = 0u; i < n; ++i) {
        filter(4u + i, pdu2_pgns[i] << 8, 0x03FFFF00u); /* the PGN (DP, PF, PS), any priority and source */
    }
    CAN_FA1R = (1u << (4u + n)) - 1u;
    CAN_FMR &= ~1u;
}

int ap_hal_can_init(void)
{
    RCC_AHB1ENR |= 1u << 1; /* GPIOB */
    RCC_APB1ENR |= 1u << 25; /* CAN1 */
    /* PB8 CAN1_RX, PB9 CAN1_TX: alternate function 9 */
    GPIOB_MODER = (GPIOB_MODER & ~(0xFu << 16)) | (0xAu << 16);
    GPIOB_AFRH = (GPIOB_AFRH & ~0xFFu) | 0x99u;
    CAN_MCR = 1u; /* init request, leave sleep */
    while ((CAN_MSR & 1u) == 0u) {
    }
    CAN_MCR = 1u | (1u << 6) | (1u << 2); /* INRQ, ABOM (bus-off recovery), TXFP (chronological) */
    /* 250 kbit/s from 42 MHz: BRP 12 (3.5 MHz), TS1 11 tq, TS2 2 tq, SJW 1 */
    CAN_BTR = (12u - 1u) | ((11u - 1u) << 16) | ((2u - 1u) << 20) | (0u << 24);
    can_filters();
    CAN_IER = (1u << 1) | (1u << 0); /* FIFO 0 message pending, transmit mailbox empty */
    NVIC_ISER(0) = (1u << CAN1_TX_IRQ) | (1u << CAN1_RX0_IRQ);
    CAN_MCR &= ~1u; /* leave init: synchronise on the bus */
    uint32_t spins = 0u;
    while ((CAN_MSR & 1u) != 0u) {
        if (++spins > 10000000u) {
            return -1; /* no bus (11 recessive bits never seen) */
        }
    }
    return 0;
}

void can1_rx0_handler(void);
void can1_rx0_handler(void)
{
    while ((CAN_RF0R & 3u) != 0u) {
        uint32_t ri = CAN_RI0R;
        if ((ri & 4u) != 0u && (ri & 2u) == 0u && rxq_head - rxq_tail < RXQ) { /* extended data frame */
            ap_can_frame_t *f = &rxq[rxq_head & (RXQ - 1u)];
            uint32_t lo = CAN_RDL0R, hi = CAN_RDH0R;
            f->id = ri >> 3;
            f->len = (uint8_t)(CAN_RDT0R & 0xFu) > 8u ? 8u : (uint8_t)(CAN_RDT0R & 0xFu);
            for (uint32_t k = 0u; k < 4u; ++k) {
                f->data[k] = (uint8_t)(lo >> (8u * k));
                f->data[4u + k] = (uint8_t)(hi >> (8u * k));
            }
            rxq_head = rxq_head + 1u;
        } else if ((ri & 4u) != 0u) {
            rx_overruns++;
        }
        CAN_RF0R = 1u << 5; /* release the FIFO output mailbox */
    }
}

/* fill the empty mailboxes from the transmit ring (the interrupt and ap_hal_can_send) */
static void can_kick(void)
{
    while (txq_tail != txq_head) {
        uint32_t tsr = CAN_TSR;
        uint32_t box;
        if ((tsr & (1u << 26)) != 0u) {
            box = 0u;
        } else if ((tsr & (1u << 27)) != 0u) {
            box = 1u;
        } else if ((tsr & (1u << 28)) != 0u) {
            box = 2u;
        } else {
            return;
        }
        const ap_can_frame_t *f = &txq[txq_tail & (TXQ - 1u)];
        uint32_t lo = 0u, hi = 0u;
        for (uint32_t k = 0u; k < 4u; ++k) {
            lo |= (uint32_t)f->data[k] << (8u * k);
            hi |= (uint32_t)f->data[4u + k] << (8u * k);
        }
        CAN_TDTR(box) = f->len;
        CAN_TDLR(box) = lo;
        CAN_TDHR(box) = hi;
        CAN_TIR(box) = (f->id << 3) | 4u | 1u; /* extended, transmit request */
        txq_tail = txq_tail + 1u;
    }
}

void can1_tx_handler(void);
void can1_tx_handler(void)
{
    CAN_TSR = (1u << 0) | (1u << 8) | (1u << 16); /* clear the request-completed flags */
    can_kick();
}

int ap_hal_can_send(const ap_can_frame_t *frame)
{
    int r = 0;
    __asm__ volatile("cpsid i" ::: "memory");
    if (txq_head - txq_tail >= TXQ || frame->len > 8u) {
        r = -1;
    } else {
        txq[txq_head & (TXQ - 1u)] = *frame;
        txq_head = txq_head + 1u;
        can_kick();
    }
    __asm__ volatile("cpsie i" ::: "memory");
    return r;
}

/* NMEA 0183 in: this board has no second UART wired yet (the all-NMEA 2000 wiring) */
unsigned ap_hal_n0183_read(char *buf, unsigned max)
{
    (void)buf;
    (void)max;
    return 0u;
}

/* the node's wait inside a poll: asleep until an interrupt (CAN, SysTick); no NMEA 0183 line ever waits */
void ap_hal_idle(void) { __asm__ volatile("wfi" ::: "memory"); }

int ap_hal_can_receive(ap_can_frame_t *frame)
{
    if (rxq_tail == rxq_head) {
        return 0;
    }
    *frame = rxq[rxq_tail & (RXQ - 1u)];
    rxq_tail = rxq_tail + 1u;
    return 1;
}

/* ---- storage: flash sector 1 ---- */
#define NV_SIZE 128u
static uint8_t nv[NV_SIZE];

static void flash_wait(void)
{
    while ((FLASH_SR & (1u << 16)) != 0u) {
    }
}

uint16_t ap_hal_nv_size(void) { return (uint16_t)NV_SIZE; }

int ap_hal_nv_read(uint16_t offset, uint8_t *buf, uint16_t n)
{
    if ((uint32_t)offset + n > NV_SIZE) {
        return -1;
    }
    for (uint32_t i = 0u; i < n; ++i) {
        buf[i] = nv[offset + i];
    }
    return 0;
}

int ap_hal_nv_write(uint16_t offset, const uint8_t *buf, uint16_t n)
{
    uint32_t i;
    if ((uint32_t)offset + n > NV_SIZE) {
        return -1;
    }
    for (i = 0u; i < n; ++i) {
        nv[offset + i] = buf[i];
    }
    /* erase the sector, program the image whole (32-bit words, PSIZE x32 at 2.7-3.6 V) */
    if ((FLASH_CR & (1u << 31)) != 0u) {
        FLASH_KEYR = 0x45670123u;
        FLASH_KEYR = 0xCDEF89ABu;
    }
    flash_wait();
    FLASH_SR = 0xF3u; /* clear the error flags */
    FLASH_CR = (2u << 8) | (NV_SECTOR << 3) | (1u << 1); /* PSIZE x32, SNB, SER */
    FLASH_CR |= 1u << 16; /* STRT */
    flash_wait();
    FLASH_CR = (2u << 8) | 1u; /* PG */
    for (i = 0u; i < NV_SIZE; i += 4u) {
        uint32_t w = (uint32_t)nv[i] | ((uint32_t)nv[i + 1u] << 8) | ((uint32_t)nv[i + 2u] << 16) |
                     ((uint32_t)nv[i + 3u] << 24);
        *(volatile uint32_t *)(NV_ADDR + i) = w;
        flash_wait();
    }
    FLASH_CR = 1u << 31; /* lock */
    return (FLASH_SR & 0xF2u) != 0u ? -1 : 0;
}

static void nv_init(void)
{
    for (uint32_t i = 0u; i < NV_SIZE; ++i) {
        nv[i] = *(const volatile uint8_t *)(NV_ADDR + i); /* erased flash reads 0xFF */
    }
}

/* ---- main loop ---- */
int main(void);
int main(void)
{
    SCB_CPACR |= 0xFu << 20; /* the FPU (the firmware uses none; newlib's memcpy may) */
    clocks_init();
    nv_init();
    SYST_RVR = systick_reload;
    SYST_CVR = 0u;
    SYST_CSR = 3u;
    ap_app_boot();
    for (;;) {
        int did = ap_app_poll() > 0;
        if (tick_pending != 0u) {
            tick_pending = 0u;
            in_tick = 1u;
            ap_task_tick();
            in_tick = 0u;
            did = 1;
        }
        __asm__ volatile("cpsid i" ::: "memory");
        if (!did && rxq_tail == rxq_head && tick_pending == 0u) {
            __asm__ volatile("wfi" ::: "memory");
        }
        __asm__ volatile("cpsie i" ::: "memory");
    }
}

/* ---- reset and vectors ---- */
#include "cortexm_crt0.h"
void reset_handler(void);
void fault_handler(void);

void reset_handler(void)
{
    crt0_init();
    (void)main();
    for (;;) {
    }
}

void fault_handler(void)
{
    for (;;) {
    }
}

#define V(f) ((void (*)(void))(f))
__attribute__((section(".vectors"), used)) static void (*const vector_table[16 + 21])(void) = {
    V(&__stack), reset_handler, fault_handler, fault_handler, fault_handler, fault_handler, fault_handler,
    0, 0, 0, 0, fault_handler, fault_handler, 0, fault_handler, systick_handler,
    /* IRQ 0..18: unused */
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    can1_tx_handler,  /* IRQ 19: CAN1 TX */
    can1_rx0_handler, /* IRQ 20: CAN1 RX0 */
};
