/* The Cortex-M SysTick as the HAL's task timer and clock (ap_hal_timer_*, ap_hal_millis, ap_board_now):
 * the same on every Cortex-M board, so included by each board file rather than written in each. The board
 * defines before including it: REG(addr), COUNTS_PER_MS (SysTick counts per ms), SYSTICK_FREE_RUN_MS (the
 * period from reset until ap_hal_timer_start) and SYSTICK_CSR_ON (SYST_CSR to start: interrupt + enable
 * + the board's clock source). It defines the state the board's main loop and tick share with the
 * interrupt: timer_on, tick_pending, in_tick, overrun. The clock is (base at the last reload change) +
 * wraps x period + the counts into the period. */
#ifndef CORTEXM_SYSTICK_H
#define CORTEXM_SYSTICK_H

#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define SCB_ICSR REG(0xE000ED04u)

static volatile uint32_t systick_wraps;
static uint32_t systick_reload = SYSTICK_FREE_RUN_MS * COUNTS_PER_MS - 1u;
static uint32_t period_ms = SYSTICK_FREE_RUN_MS;
static uint32_t millis_base;
static uint64_t counts_base;
static volatile uint8_t timer_on, tick_pending, in_tick, overrun;

void systick_handler(void);
void systick_handler(void)
{
    systick_wraps = systick_wraps + 1u;
    if (timer_on != 0u) {
        if (in_tick != 0u || tick_pending != 0u) {
            overrun = 1u; /* the period ended while the tick ran, or before the main loop took it */
        }
        tick_pending = 1u;
    }
}

/* wraps and the counts into the period, consistent with each other; with the interrupts masked a wrap
 * whose handler has not run yet is pending (ICSR.PENDSTSET): counted when the counter has reloaded */
static uint32_t systick_read(uint32_t *into)
{
    uint32_t w1, w2, cvr;
    do {
        w1 = systick_wraps;
        cvr = SYST_CVR;
        w2 = systick_wraps;
    } while (w1 != w2);
    if ((SCB_ICSR & (1u << 26)) != 0u && cvr > systick_reload / 2u) {
        w1++;
    }
    *into = systick_reload - cvr;
    return w1;
}

uint64_t ap_board_now(void)
{
    uint32_t into, w = systick_read(&into);
    return counts_base + (uint64_t)w * ((uint64_t)systick_reload + 1u) + into;
}

uint32_t ap_board_counts_per_ms(void) { return COUNTS_PER_MS; }

uint32_t ap_hal_millis(void)
{
    uint32_t into, w = systick_read(&into);
    return millis_base + w * period_ms + into / COUNTS_PER_MS;
}

int ap_hal_timer_start(uint16_t ms)
{
    uint32_t reload = (uint32_t)ms * COUNTS_PER_MS;
    if (ms == 0u || reload - 1u > 0xFFFFFFu) {
        return -1; /* SysTick's 24 bits */
    }
    uint32_t m = ap_hal_millis();
    uint64_t c = ap_board_now();
    SYST_CSR = 0u;
    millis_base = m;
    counts_base = c;
    systick_wraps = 0u;
    systick_reload = reload - 1u;
    period_ms = ms;
    SYST_RVR = systick_reload;
    SYST_CVR = 0u;
    tick_pending = 0u;
    overrun = 0u;
    timer_on = 1u;
    SYST_CSR = SYSTICK_CSR_ON;
    return 0;
}

uint8_t ap_hal_timer_overrun(void)
{
    uint8_t o = overrun;
    overrun = 0u;
    return o;
}

#endif
