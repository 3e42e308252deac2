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

/* memcpy and memset, the two C library functions the image calls (gcc makes them of struct copies and
 * clears: the configuration at boot, a settings slot when it is saved), as plain byte loops: newlib-nano's
 * are the Cortex-M word-at-a-time versions, 308 + 162 B of flash for copies off the tick's path (a board
 * file that includes this one needs -fno-tree-loop-distribute-patterns, or gcc turns these loops back into
 * calls of themselves). `used`: kept through -flto for the calls code generation makes. */
#include <stddef.h>

__attribute__((used)) void *memcpy(void *dst, const void *src, size_t n);
__attribute__((used)) void *memcpy(void *dst, const void *src, size_t n)
{
    unsigned char *d = (unsigned char *)dst;
    const unsigned char *s = (const unsigned char *)src;
    while (n-- != 0u) {
        *d++ = *s++;
    }
    return dst;
}

__attribute__((used)) void *memset(void *dst, int c, size_t n);
__attribute__((used)) void *memset(void *dst, int c, size_t n)
{
    unsigned char *d = (unsigned char *)dst;
    while (n-- != 0u) {
        *d++ = (unsigned char)c;
    }
    return dst;
}

#endif
