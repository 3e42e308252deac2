/* Linker script of the PIL image on QEMU's mps2-an386 (Cortex-M4): FLASH 4 MB at 0x00000000, RAM 4 MB at
 * 0x20000000. The stack is a fixed region after .bss (AP_STACK bytes), so `size` reports the whole RAM
 * the image needs; a real board changes MEMORY only. */
ENTRY(reset_handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* 1.5 KiB (pilburst; was 2 KiB): the deepest stack measured is 824 B (`make pil PIL_DEFS=-DAP_STACK_PAINT`:
 * the stack painted at reset, its untouched words counted at the SLCAN close; the PIL scenario on both
 * wirings, the boot, the claims, the plant's requests, the NMEA 0183 port) */
AP_STACK = DEFINED(AP_STACK) ? AP_STACK : 1536;

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  . = ALIGN(4);
  __data_load = .;
  .data : AT(__data_load)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM

  .bss (NOLOAD) :
  {
    __bss_start__ = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end__ = .;
  } > RAM

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_bottom = .;
    . += AP_STACK;
    __stack = .;
  } > RAM
}
