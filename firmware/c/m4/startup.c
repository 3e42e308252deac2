/* Start-up for the Cortex-M4 runner on QEMU mps2-an386: the vector table (initial stack pointer, reset
 * handler, fault handlers) and a reset handler that copies .data, clears .bss and enters newlib's _start
 * (which, with rdimon.specs, sets up semihosting, calls main and exits through semihosting). */
#include <stdint.h>

extern uint32_t __data_load, __data_start, __data_end, __bss_start__, __bss_end__, __stack;
extern void _start(void);

void reset_handler(void);
void fault_handler(void);

void reset_handler(void)
{
    const uint32_t *src = &__data_load;
    uint32_t *dst = &__data_start;
    while (dst < &__data_end) {
        *dst++ = *src++;
    }
    for (dst = &__bss_start__; dst < &__bss_end__; ++dst) {
        *dst = 0u;
    }
    /* Enable the FPU coprocessors (CPACR CP10/CP11) in case newlib's start-up touches them. */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    _start();
    for (;;) {
    }
}

void fault_handler(void)
{
    /* A fault: stop here; QEMU's -d or a debugger shows the state. The runner's exit code never arrives,
     * and the harness reports a timeout. */
    for (;;) {
    }
}

__attribute__((section(".vectors"), used))
static void (*const vector_table[16])(void) = {
    (void (*)(void))(&__stack), /* initial SP */
    reset_handler,              /* reset */
    fault_handler,              /* NMI */
    fault_handler,              /* HardFault */
    fault_handler,              /* MemManage */
    fault_handler,              /* BusFault */
    fault_handler,              /* UsageFault */
    0, 0, 0, 0,                 /* reserved */
    fault_handler,              /* SVCall */
    fault_handler,              /* DebugMon */
    0,                          /* reserved */
    fault_handler,              /* PendSV */
    fault_handler,              /* SysTick (polled, its interrupt stays off) */
};
