/* The C run-time start of a Cortex-M image (reset_handler's first work): .data copied from its load address
 * in flash, .bss zeroed, with the linker script's symbols. The same on every Cortex-M board, so included by
 * each board file rather than written in each (as cortexm_systick.h). */
#ifndef CORTEXM_CRT0_H
#define CORTEXM_CRT0_H

#include <stdint.h>

extern uint32_t __data_load, __data_start, __data_end, __bss_start__, __bss_end__, __stack;

static inline void crt0_init(void)
{
    const uint32_t *src = &__data_load;
    uint32_t *dst = &__data_start;
    while (dst < &__data_end) {
        *dst++ = *src++;
    }
    for (dst = &__bss_start__; dst < &__bss_end__; ++dst) {
        *dst = 0u;
    }
}

#endif
